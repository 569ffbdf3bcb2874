"""The rigid models, declared once (docs/model.md Sec. 2 and Sec. 4).

Every dispatch on a model reads :data:`REGISTRY`: the equations of motion and tensions of
:mod:`tethermodel.eom`, the engine's kernel ids, the CLI's choices, the claims' columns, the
dashboard's models and colours. A model is its gravity field (a leaf of
:mod:`tethermodel.rhs`) inside one of two equation forms: the nonlinear form of model.md
Sec. 2, or Eq. (5) as printed. Each branch on a gravity or a form names every case it
handles and raises for any other, so a model that a branch does not know fails loudly.

A new model that reuses a gravity field is one entry here; a new field is one leaf in
:mod:`tethermodel.rhs`, one entry in :data:`GRAVITIES`, and its branch in each function that
raises for an unknown field (``eom.gravity``, ``eom.potential``, the engine's ``_accel``).
"""

from __future__ import annotations

from dataclasses import dataclass

# the gravity fields, in the engine's numbering of them (its kernels branch on the number)
GRAVITIES = ("note", "tidal", "exact")
# the equation forms: the nonlinear one of model.md Sec. 2, and Eq. (5) as printed
FORMS = ("nonlinear", "eq5")
PRINTED_ID = len(GRAVITIES)  # the engine's id of Eq. (5) as printed (after the fields)


@dataclass(frozen=True)
class Model:
    """One rigid model.

    Attributes
    ----------
    name : str
        Its id in the API, the CLI and the URL.
    label : str
        Words for titles and verdicts.
    column : str
        Its column in the claims table (:data:`tethermodel.claims.COLUMNS`).
    gravity : {"note", "tidal", "exact"}
        The gravity-gradient field of its equations of motion (model.md Sec. 2).
    form : {"nonlinear", "eq5"}
        The nonlinear equations of model.md Sec. 2 or Eq. (5) as printed.
    ratio_formula : str or None
        Its closed form of the small-angle steady alpha2/alpha1
        (:func:`tethermodel.steady_ratio`), or None (Eq. (5) has none of its own).
    """

    name: str
    label: str
    column: str
    gravity: str
    form: str
    ratio_formula: str | None

    def __post_init__(self) -> None:
        if self.gravity not in GRAVITIES:
            raise ValueError(f"gravity must be one of {', '.join(GRAVITIES)}, "
                             f"got {self.gravity!r}")
        if self.form not in FORMS:
            raise ValueError(f"form must be one of {', '.join(FORMS)}, got {self.form!r}")

    @property
    def nonlinear(self) -> bool:
        """True for the nonlinear form (the models drawn side by side)."""
        return self.form == "nonlinear"

    @property
    def needs_lam(self) -> bool:
        """True when the model needs lam = L1/p (inverse-square gravity)."""
        return self.gravity == "exact"

    @property
    def field(self) -> str:
        """The field its tensions use (model.md Sec. 4): inverse-square gravity for the
        exact model, else the tidal field (the field consistent with the Note's expansion
        order, for the Note's models too)."""
        return "exact" if self.gravity == "exact" else "tidal"

    @property
    def kernel_id(self) -> int:
        """The engine's id: its gravity field's number, or :data:`PRINTED_ID`."""
        return GRAVITIES.index(self.gravity) if self.nonlinear else PRINTED_ID


REGISTRY: dict[str, Model] = {m.name: m for m in (
    Model("note", "the Note's model", "note_model", "note", "nonlinear", "note"),
    Model("tidal", "consistent gravity", "consistent", "tidal", "nonlinear", "consistent"),
    Model("exact", "exact gravity", "exact_gravity", "exact", "nonlinear", "consistent"),
    Model("note-linear", "Eq. (5) as printed", "note_linear", "note", "eq5", None),
)}
MODELS = tuple(REGISTRY)
NONLINEAR_MODELS = tuple(n for n, m in REGISTRY.items() if m.nonlinear)


def get(name: str, allowed: tuple[str, ...] | None = None) -> Model:
    """The model named ``name``, if it is one of ``allowed`` (default: every model of
    :data:`REGISTRY`); else ``ValueError``."""
    allowed = tuple(REGISTRY) if allowed is None else allowed
    if not isinstance(name, str) or name not in allowed:
        raise ValueError(f"model must be one of {', '.join(allowed)}, got {name!r}")
    return REGISTRY[name]
