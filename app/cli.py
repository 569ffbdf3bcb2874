"""``tethermodel``, the console script: the model's headless commands
(:mod:`tethermodel.cli`) and the two that draw the dashboard's views, ``figure`` and
``report`` (HTML, PNG, SVG, PDF), with every review input of :class:`app.inputs.Inputs`."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import tethermodel as tm
from tethermodel import cli
from tethermodel.cli import MISSION_OPTIONS, NOT_APPLICABLE, check_options, emit, nonlinear
from tethermodel.files import check_file, output_dir

from .compute import RESOLUTIONS
from .inputs import CONTROLS, DEFAULT, FIELDS, Inputs, names

# the review inputs that the shared options set (the rest are VIEW_FIELDS)
SHARED_FIELDS = ("eps_m", "eps_L", "e", "H", "atmosphere", "probe_altitude", "models", "drag")
# every other field of app.inputs.Inputs, an option of `figure` and `report` in the field's
# unit (the dashboard's), so that they can draw every review the dashboard can
VIEW_FIELDS = tuple(f for f in FIELDS if f not in SHARED_FIELDS)
VIEW_COMMANDS = ("figure", "report")  # (--resolution: a stage of app.compute.RESOLUTIONS,
# whose grids each figure's title states)
# the shared options the views would ignore, and why (beside the headless commands')
VIEWS_ONLY = (tuple(o for o in MISSION_OPTIONS if MISSION_OPTIONS[o][0] not in VIEW_FIELDS),
              "the figures and the report draw the dashboard's "
              "mission (app.inputs.Inputs); the mission options apply to the model commands")
REFUSALS = {**NOT_APPLICABLE, **dict.fromkeys(VIEW_COMMANDS, VIEWS_ONLY)}


def _inputs(a) -> Inputs:
    """The review inputs of a view command's line (validated: a bad value raises
    ValueError)."""
    check_options(a)
    # the chosen model first (the single-model figures), the dashboard's others after it
    models = ((a.model,) if a.model in tm.NONLINEAR_MODELS else ()) + tuple(
        m for m in DEFAULT.models if m != a.model)
    # the other fields, each None unless given
    extra = {n: v for n in VIEW_FIELDS if (v := getattr(a, n, None)) is not None}
    _check_view_fields(extra)
    inputs = Inputs(eps_m=a.eps_m, eps_L=a.eps_L, e=a.e, H=a.H, atmosphere=a.atmosphere,
                    probe_altitude=a.probe_altitude, models=models, drag=a.drag, **extra)
    inputs.mission()  # validates the physical inputs before any work
    return inputs


def _check_view_fields(values: dict) -> None:
    """Each review input given within its control's bounds (as the dashboard's slider and
    URL hold them: :data:`app.inputs.CONTROLS`), named as the option, in its unit."""
    for name, value in values.items():
        c = CONTROLS[name]
        if c["bounds"] is not None and not isinstance(value, bool):
            unit = f" [{c['unit']}]" if c["unit"] else ""
            tm.params.check_range(f"--{name.replace('_', '-')}{unit}", value, *c["bounds"],
                                  lo_open=False, hi_open=False)


def _add_view_fields(p: argparse.ArgumentParser) -> None:
    """The review inputs beyond the shared options (:data:`VIEW_FIELDS`), each as
    ``--field-name`` with its unit and default from app.inputs.Inputs (None unless given);
    the tether's fields that are also mission options are the shared options'
    (:func:`tethermodel.cli.add_common`)."""
    taken = {field for field, _, _ in MISSION_OPTIONS.values()}
    g = p.add_argument_group("review inputs (the dashboard's other controls, app.inputs.Inputs)")
    for f in dataclasses.fields(Inputs):
        if f.name not in VIEW_FIELDS or f.name in taken:
            continue
        unit = f.metadata.get("unit", "")
        help_ = (f"{f.metadata.get('help', f.name)}{' [' + unit + ']' if unit else ''} "
                 f"({','.join(f.default) if isinstance(f.default, tuple) else f.default})")
        kind = type(f.default)
        if kind is bool:
            g.add_argument("--" + f.name.replace("_", "-"),
                           action=argparse.BooleanOptionalAction, default=None, help=help_)
        else:
            g.add_argument("--" + f.name.replace("_", "-"), default=None, help=help_,
                           type=names if kind is tuple else kind)


def cmd_figure(a) -> None:
    from .report import figure, save_figure

    nonlinear(a)
    inputs = _inputs(a)  # validated before any work
    out = Path(a.out)
    check_file(out.with_suffix(".html"))
    html, png, svg = save_figure(figure(a.name, inputs, RESOLUTIONS[a.resolution]), out,
                                 a.scale)
    emit(a, [{"html": str(html), "png": str(png), "svg": str(svg)}])


def cmd_report(a) -> None:
    from .report import save_report

    nonlinear(a)
    inputs = _inputs(a)
    output_dir(Path(a.out))  # refused before any work if it cannot be one
    html, pdf = save_report(Path(a.out), inputs, RESOLUTIONS[a.resolution])
    emit(a, [{"report": str(html), "pdf": str(pdf)}])


def _views(add) -> None:
    """Adds ``figure`` and ``report`` to the command line (:func:`tethermodel.cli.parser`)."""
    p = add("figure", cmd_figure, "write a dashboard figure as HTML and PNG", lumped=True)
    p.add_argument("name", help="a view of the dashboard that exports a figure "
                                "(app.views.FIGURES: fig1, fig2, modes, history)")
    p.add_argument("--out", required=True, help="file name; .html (interactive), .png (2x, "
                                                "no toolbar) and .svg are written")
    p.add_argument("--resolution", choices=list(RESOLUTIONS), default="fine",
                   help="the dashboard's stage whose resolution Fig. 1 and Fig. 2 have "
                        "(fine: 200 e, 50 x 50 cells; coarse: seconds for a draft)")
    p.add_argument("--scale", type=int, choices=[2, 3], default=2,
                   help="the PNG's pixels per figure pixel (print resolution)")
    _add_view_fields(p)
    p = add("report", cmd_report, "write the design-review report (HTML and PDF) into a "
                                  "directory", lumped=True)
    p.add_argument("--out", required=True, help="directory: report.html, report.pdf")
    p.add_argument("--resolution", choices=list(RESOLUTIONS), default="fine",
                   help="as for figure")
    _add_view_fields(p)


def parser() -> cli.Parser:
    """The whole command line's parser: the headless commands and the views'."""
    return cli.parser(_views, REFUSALS)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code (2 for bad input)."""
    return cli.main(argv, _views, REFUSALS)


def entry() -> None:
    """Console script entry point."""
    sys.exit(main())
