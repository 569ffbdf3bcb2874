"""The import tiers of the package (issue 28 item 8), read from the source, not imported.

core -> integrators -> analyses -> commands (the headless CLI) -> app: a module imports from
its own tier or a lower one, never a higher one, and never a private name (``_x``) of
another module, neither by ``from m import _x`` nor as ``m._x``. ``tethermodel/__init__.py``
is the package's face and may import from every tier.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TIERS = {
    "core": ("params", "models", "rhs", "eom", "drag", "atmosphere", "mission", "linear", "jit",
             "review", "files", "envelope"),
    "integrators": ("simulate", "engine", "maps", "lumped"),
    "analyses": ("asymptotics", "steady", "feasibility", "budget", "uncertainty", "claims",
                 "release", "studies", "selection"),
    "commands": ("cli",),
}
RANK = {"core": 0, "integrators": 1, "analyses": 2, "commands": 3, "app": 4}


def _module(path: Path) -> str:
    """'tethermodel.lumped.run' of tethermodel/lumped/run.py (packages by their __init__)."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _tier(module: str) -> str | None:
    """The tier of a module of ours, or None for anything else (the standard library,
    numpy, ...)."""
    parts = module.split(".")
    if parts[0] == "app":
        return "app"
    if parts[0] != "tethermodel" or len(parts) == 1:
        return None
    for tier, names in TIERS.items():
        if parts[1] in names:
            return tier
    raise AssertionError(f"{module} is in no tier: add it to TIERS")


def _sources() -> list[Path]:
    return sorted([*(ROOT / "tethermodel").rglob("*.py"), *(ROOT / "app").rglob("*.py")])


def _is_module(name: str) -> bool:
    """True if ``name`` is a module or package of ours."""
    f = ROOT / name.replace(".", "/")
    return f.with_suffix(".py").exists() or (f / "__init__.py").exists()


def _imports(path: Path, source: str):
    """(line, imported module, names or None, the names bound) of a source at ``path``."""
    me = _module(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for a in node.names:
                out.append((node.lineno, a.name, None, {a.asname or a.name.split(".")[0]}))
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")
                up = up[:len(up) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            out.append((node.lineno, base, [a.name for a in node.names],
                        {a.asname or a.name for a in node.names}))
    return out


def _violations(path: Path, source: str) -> list[str]:
    """What the source of the module at ``path`` breaks of the tiers' rules."""
    me = _module(path)
    mine = _tier(me)
    bad = []
    modules = set()  # local names bound to a module of ours (for m._x below)
    for line, target, names, bound in _imports(path, source):
        if names is None:  # import m (as n)
            found = [(target, bound)]
        else:  # from m import a (a module of ours, or a name of m)
            found = [(f"{target}.{n}", {n}) if _is_module(f"{target}.{n}") else (target, set())
                     for n in names]
        for full, local in found:
            tier = _tier(full) if _is_module(full) or _tier(full) else None
            if tier is None:
                continue
            modules |= local & bound
            if me != "tethermodel" and RANK[tier] > RANK[mine]:
                bad.append(f"line {line}: a module of {mine} imports {full} ({tier})")
        for n in names or ():
            if n.startswith("_") and not n.startswith("__"):
                bad.append(f"line {line}: imports the private {target}.{n}")
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                and node.value.id in modules and node.attr.startswith("_") \
                and not node.attr.startswith("__"):
            bad.append(f"line {node.lineno}: reads the private {node.value.id}.{node.attr}")
    return bad


def test_every_module_of_ours_is_in_a_tier():
    for path in _sources():
        _tier(_module(path))  # raises for a module that no tier lists


@pytest.mark.parametrize("path", _sources(), ids=lambda p: str(p.relative_to(ROOT)))
def test_a_module_imports_from_its_tier_or_below_and_no_private_name(path):
    bad = _violations(path, path.read_text())
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("where, source, found", [
    ("tethermodel/eom.py", "from .engine import run_batch\n", "a module of core imports"),
    ("tethermodel/engine.py", "from . import steady\n", "imports tethermodel.steady"),
    ("tethermodel/lumped/run.py", "from ..claims import claims\n", "of integrators imports"),
    ("tethermodel/maps.py", "from .engine import _JIT\n", "the private tethermodel.engine._JIT"),
    ("tethermodel/maps.py", "from . import engine\nx = engine._plan\n", "reads the private"),
    ("tethermodel/claims.py", "import app.plots\n", "imports app.plots (app)"),
])
def test_the_check_finds_an_import_against_the_tiers(where, source, found):
    """The rules above, held to sources that break them (and to their fixes)."""
    bad = _violations(ROOT / where, source)
    assert len(bad) == 1 and found in bad[0], bad
    assert not _violations(ROOT / where, "import math\nfrom .params import Params\n")


def test_the_model_never_imports_the_app():
    """(the tiers say as much; this names the rule of the design card)"""
    for path in (ROOT / "tethermodel").rglob("*.py"):
        for line, target, _, _ in _imports(path, path.read_text()):
            assert target.split(".")[0] != "app", f"{path}:{line} imports {target}"
