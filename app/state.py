"""Dashboard state: every control as a param Parameter (no Panel import here)."""

from __future__ import annotations

import dataclasses
import re
import urllib.parse
import weakref

import param

import tethermodel as tm

from .inputs import FIELDS, Inputs, names

# control -> URL query name (the contract of design-review links): the controls' own names
QUERY = {name: name for name in FIELDS}

# every DashboardState not yet garbage-collected: one per open session (the server's
# /sessions endpoint reports it, and tests check that closed sessions free theirs)
LIVE_STATES: weakref.WeakSet = weakref.WeakSet()


def _parameter(f: dataclasses.Field) -> param.Parameter:
    """The state's parameter for field ``f`` of :class:`Inputs`: its type's kind of
    parameter with the field's default and its declaration's bounds, step, label, doc and
    choices (:func:`app.inputs._control`)."""
    c = f.metadata
    shown = {"doc": c["doc"]} | ({"label": c["label"]} if c["label"] else {})
    if isinstance(f.default, bool):
        return param.Boolean(f.default, **shown)
    if isinstance(f.default, int):
        return param.Integer(f.default, bounds=c["bounds"], **shown)
    if isinstance(f.default, float):
        return param.Number(f.default, bounds=c["bounds"], step=c["step"], **shown)
    if isinstance(f.default, tuple):
        return param.ListSelector(default=list(f.default), objects=list(c["choices"]), **shown)
    return param.Selector(default=f.default, objects=list(c["choices"]), **shown)


# a parameter per field of Inputs, made from the field's declaration (app.inputs)
_Controls = param.parameterized_class(
    "_Controls", {f.name: _parameter(f) for f in dataclasses.fields(Inputs)})


class DashboardState(_Controls):
    """What the user has chosen: a parameter per field of :class:`app.inputs.Inputs`, of the
    same name and default, with the control's bounds, step, label and doc as the field
    declares them."""

    def __init__(self, **params):
        super().__init__(**params)
        LIVE_STATES.add(self)

    def inputs(self) -> Inputs:
        """The current controls as one frozen value (the argument of every figure)."""
        return Inputs(**{name: getattr(self, name) for name in FIELDS})

    def mission(self) -> tm.Mission:
        """The Mission of the current controls (total tether 100 km, Note Sec. II)."""
        return self.inputs().mission()

    def params(self) -> tm.Params:
        """Dimensionless parameters (with lam) of the current controls."""
        return self.mission().params()

    def apply_query(self, query) -> list[str]:
        """Set controls from a URL query; return one plain-text message per refused value.

        Parameters
        ----------
        query : mapping
            Query name -> raw value: a string, or the list of every value the URL gave that
            name (as Tornado's ``request.arguments``, bytes or str). Each value is parsed
            strictly by the control's type (:func:`parse_value`): a number in ASCII decimal
            form, ``true``/``false``, a name from the control's list, a comma-separated or
            JSON list without repeats. A refused value (or a name given more than once)
            leaves the default; unknown names are listed once.

        Returns
        -------
        list of str
            Messages meant to be shown as text (never as HTML or Markdown).
        """
        errors, unknown = [], []
        names = {q: p for p, q in QUERY.items()}
        for qname, raw in query.items():
            qname = _text(qname)
            if qname.startswith("bokeh-"):
                continue  # the server's own arguments (session id, absolute URL)
            if qname not in names:
                unknown.append(qname)
                continue
            values = list(raw) if isinstance(raw, list | tuple) else [raw]
            pname = names[qname]
            p = self.param[pname]
            if len(values) != 1:
                errors.append(f"{qname} was given {len(values)} times; using the default "
                              f"{_show(getattr(self, pname))}")
                continue
            text = _text(values[0])
            try:
                value = parse_value(p, text)
                setattr(self, pname, value)  # param checks the bounds
            except ValueError as exc:  # a reason of parse_value's, or param's bounds check
                reason = str(exc) if str(exc).startswith(" (") else ""
                errors.append(f"{qname} must be {_valid(p)}{reason}, got {_show(text)}; "
                              f"using the default {_show(getattr(self, pname))}")
        if unknown:
            shown = ", ".join(_show(n) for n in unknown[:MAX_LISTED])
            more = f" and {len(unknown) - MAX_LISTED} more" if len(unknown) > MAX_LISTED else ""
            errors.append(f"unknown URL parameters ignored: {shown}{more}")
        return errors

    def query(self) -> str:
        """The URL query of the current controls (``?eps_m=0.5&...``), which
        :meth:`apply_query` reads back to the same state."""
        return "?" + urllib.parse.urlencode(
            {q: format_value(self.param[p], getattr(self, p)) for p, q in QUERY.items()},
            safe=",")


# a value longer than this is refused unread; messages show at most SHOWN characters of it
MAX_VALUE_CHARS = 200
SHOWN = 40
MAX_LISTED = 10  # unknown names listed by name
NON_EMPTY = ("models",)  # list controls that need at least one entry
_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]{1,3})?")
_INTEGER = re.compile(r"[+-]?[0-9]{1,9}")


def _text(raw) -> str:
    """A query name or value as text (bytes decoded as UTF-8, undecodable bytes replaced)."""
    if isinstance(raw, bytes):
        return raw.decode("utf-8", errors="replace")
    return raw if isinstance(raw, str) else repr(raw)


def _show(value) -> str:
    """A value for a message: its repr, cut to SHOWN characters (with the full length)."""
    text = value if isinstance(value, str) else str(value)
    if len(text) > SHOWN:
        return f"{text[:SHOWN]!r}... ({len(text)} characters)"
    return repr(text) if isinstance(value, str) else text


def parse_value(p: param.Parameter, text: str):
    """The value of control ``p`` that the URL text ``text`` stands for.

    Raises
    ------
    ValueError
        With a reason (or an empty message when the expected form says it all).
    """
    if len(text) > MAX_VALUE_CHARS:
        raise ValueError(f" (at most {MAX_VALUE_CHARS} characters)")
    text = text.strip()
    if isinstance(p, param.Boolean):
        if text.lower() not in ("true", "false", "1", "0"):
            raise ValueError("")
        return text.lower() in ("true", "1")
    if isinstance(p, param.Integer):
        if not _INTEGER.fullmatch(text):
            raise ValueError("")
        return int(text)
    if isinstance(p, param.Number):
        if not _NUMBER.fullmatch(text):
            raise ValueError("")
        return float(text)
    if isinstance(p, param.ListSelector):
        items = list(names(text))
        if len(set(items)) != len(items):
            raise ValueError(" (each at most once)")
        if not items and p.name in NON_EMPTY:
            raise ValueError(" (at least one)")
        if any(i not in p.objects for i in items):
            raise ValueError("")
        return items
    if isinstance(p, param.Selector):
        if text not in p.objects:
            raise ValueError("")
        return text
    raise ValueError("")  # pragma: no cover - every control has one of the types above


def format_value(p: param.Parameter, value) -> str:
    """``value`` of control ``p`` as URL text (what :func:`parse_value` reads)."""
    if isinstance(p, param.Boolean):
        return "true" if value else "false"
    if isinstance(p, param.ListSelector):
        return ",".join(value)
    if isinstance(p, param.Integer):
        return str(int(value))
    if isinstance(p, param.Number):
        return repr(float(value))
    return str(value)


def _valid(p: param.Parameter) -> str:
    if isinstance(p, param.ListSelector):
        return f"a comma-separated list from {', '.join(p.objects)}"
    if isinstance(p, param.Selector):
        return f"one of {', '.join(p.objects)}"
    if isinstance(p, param.Boolean):
        return "true or false"
    if isinstance(p, param.Number):
        kind = "an integer" if isinstance(p, param.Integer) else "a number"
        return f"{kind} in [{p.bounds[0]}, {p.bounds[1]}]"
    return "valid"  # pragma: no cover
