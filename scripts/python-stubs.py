#!/usr/bin/env python3
"""Writes python/kinrepair.pyi, the type stubs of the kinrepair module, from the built module itself.

    PYTHONPATH=build/python python3 scripts/python-stubs.py            # rewrite python/kinrepair.pyi
    PYTHONPATH=build/python python3 scripts/python-stubs.py --check    # exit 1 when it would change

The names, parameters, their order and kinds (positional, keyword-only) and which have defaults come
from the signatures pybind11 writes into each docstring, so the stubs cannot drift from the binding
(python/tests/test_stubs.py runs --check). Where the binding takes or returns a bare `object`, `tuple`
or `dict`, the TYPES table below says what it is (docs/python.md); a new such parameter without an
entry stops this script, so it is typed when it comes.
"""
import os
import re
import sys

import kinrepair

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "python", "kinrepair.pyi")

Report = "Dict[str, Any]"
Motion = "Dict[str, Any]"
PathArg = "Union[str, os.PathLike[str]]"
Progress = "Optional[Callable[[int, int], Any]]"
SubjectArg = "Union[Subject, str, os.PathLike[str], None]"

# (function or Class.member, parameter or "return") -> the type where pybind11 says object/tuple/dict.
TYPES = {
    ("calibrate", "return"): "Tuple[Subject, str]",
    ("corrupt", "patterns"): "Union[str, os.PathLike[str], None]",
    ("eval_methods", "subject"): SubjectArg,
    ("eval_methods", "patterns"): "Union[str, os.PathLike[str], None]",
    ("eval_methods", "progress"): Progress,
    ("eval_methods", "return"): Report,
    ("evaluate", "subject"): SubjectArg,
    ("evaluate", "return"): Report,
    ("fill", "return"): "Tuple[Take, Dict[str, Any]]",
    ("read_motion", "skeleton"): "Union[str, os.PathLike[str], None]",
    ("read_motion", "return"): Motion,
    ("repair", "subject"): SubjectArg,
    ("repair", "max_gap"): "Union[int, str, None]",
    ("repair", "decisions"): "Union[str, os.PathLike[str], None]",
    ("repair", "output"): "Union[str, os.PathLike[str], None]",
    ("repair", "progress"): Progress,
    ("repair", "return"): "Union[Tuple[Take, Dict[str, Any]], Tuple[Take, Dict[str, Any], Dict[str, Any]]]",
    ("solve", "subject"): SubjectArg,
    ("solve", "progress"): Progress,
    ("solve", "return"): Motion,
    ("write_bvh", "motion"): Motion,
    ("write_gltf", "motion"): Motion,
    ("write_gltf", "markers"): "Optional[Take]",
    ("write_gltf", "metres_per_unit"): "Optional[float]",
    ("write_gltf", "name"): "Optional[str]",
    ("Take.__init__", "valid"): "Optional[npt.ArrayLike]",
    ("Take.__init__", "positions"): "npt.ArrayLike",
    ("Take.positions", "return"): "npt.NDArray[numpy.float64]",
    ("Take.valid", "return"): "npt.NDArray[numpy.bool_]",
    ("Take.parameters", "return"): "Optional[Dict[str, Dict[str, Any]]]",
    ("Take.header", "return"): "Optional[Dict[str, str]]",
    ("Take.events", "return"): "List[Dict[str, Any]]",
    ("Take.analog", "return"): "Optional[npt.NDArray[numpy.float64]]",
    ("Take.truth", "return"): "Optional[Dict[str, Any]]",
    ("Take.truncated", "return"): "bool",
}


def split_top(text):
    """Splits at the commas outside brackets."""
    parts, depth, cur = [], 0, ""
    for ch in text:
        if ch in "[(":
            depth += 1
        elif ch in "])":
            depth -= 1
        if ch == "," and depth == 0:
            parts.append(cur.strip())
            cur = ""
        else:
            cur += ch
    if cur.strip():
        parts.append(cur.strip())
    return parts


def py_type(t, where):
    t = t.strip()
    if t in ("object", "tuple", "dict", "list", "numpy.ndarray"):
        key = where
        if key not in TYPES:
            sys.exit("python-stubs: {} {} is '{}' in the binding: give its type in TYPES".format(*where, t))
        return TYPES[key]
    if where in TYPES:
        return TYPES[where]
    t = t.replace("kinrepair.", "")
    t = t.replace("os.PathLike", PathArg)
    t = re.sub(r"numpy\.ndarray\[[^\]]*\]", "npt.NDArray[Any]", t)
    return t


def signature(doc):
    """(name, [(param, type, has_default, keyword_only)], return type) of a pybind11 docstring."""
    first = doc.strip().split("\n")[0]
    m = re.match(r"^(\w+)\((.*)\) -> (.+)$", first)
    if not m:
        return None
    params, kw_only = [], False
    for p in split_top(m.group(2)):
        if p == "*":
            kw_only = True
            continue
        name, _, rest = p.partition(":")
        typ, eq, _ = rest.partition("=")
        params.append((name.strip(), typ.strip(), bool(eq), kw_only))
    return m.group(1), params, m.group(3)


def render_function(qual, doc, indent="", method=False):
    sig = signature(doc)
    if sig is None:
        sys.exit("python-stubs: no signature in the docstring of " + qual)
    name, params, ret = sig
    out = []
    for i, (p, typ, has_default, kw_only) in enumerate(params):
        if method and i == 0 and p == "self":
            out.append(("self", None, False, False))
            continue
        out.append((p, py_type(typ, (qual, p)), has_default, kw_only))
    text, star = [], False
    for p, typ, has_default, kw_only in out:
        if kw_only and not star:
            text.append("*")
            star = True
        text.append(p if typ is None else "{}: {}{}".format(p, typ, " = ..." if has_default else ""))
    return "{}def {}({}) -> {}: ...".format(indent, name, ", ".join(text), py_type(ret, (qual, "return")))


def render_property(cls, name, prop):
    doc = prop.fget.__doc__ or ""
    m = re.match(r"^\((?:arg0|self): [\w.]+\) -> (.+)$", doc.strip().split("\n")[0])
    ret = py_type(m.group(1), ("{}.{}".format(cls, name), "return")) if m else TYPES["{}.{}".format(cls, name), "return"]
    lines = ["    @property", "    def {}(self) -> {}: ...".format(name, ret)]
    if prop.fset is not None:
        lines += ["    @{}.setter".format(name), "    def {}(self, value: {}) -> None: ...".format(name, ret)]
    return lines


def generate():
    lines = [
        "# Type stubs of the kinrepair module (docs/python.md), written by scripts/python-stubs.py from the",
        "# built module's signatures: do not edit, run the script.",
        "import os",
        "from typing import Any, Callable, Dict, List, Optional, Tuple, Union",
        "",
        "import numpy",
        "import numpy.typing as npt",
        "",
        "FILL_METHODS: List[str]",
        "",
        "class Error(Exception):",
        "    file: Optional[str]",
        "    place: Optional[str]",
        "    message: str",
        "",
    ]
    for cls in ("Skeleton", "Subject", "Take"):
        klass = getattr(kinrepair, cls)
        lines.append("class {}:".format(cls))
        init = klass.__dict__.get("__init__")
        if init is not None and init.__doc__ and init.__doc__.startswith("__init__("):
            lines.append(render_function(cls + ".__init__", init.__doc__, "    ", method=True))
        for name, member in klass.__dict__.items():
            if name.startswith("_"):
                continue
            if isinstance(member, property):
                lines += render_property(cls, name, member)
            elif callable(member):
                lines.append(render_function(cls + "." + name, member.__doc__, "    ", method=True))
            else:
                lines.append("    {}: Any".format(name))
        lines.append("")
    public = sorted(n for n in dir(kinrepair) if not n.startswith("_"))
    known = {"FILL_METHODS", "Error", "Skeleton", "Subject", "Take"}
    for name in public:
        if name in known:
            continue
        obj = getattr(kinrepair, name)
        if not callable(obj):
            sys.exit("python-stubs: the module's '{}' is neither a function nor a known name".format(name))
        lines.append(render_function(name, obj.__doc__))
    return "\n".join(lines) + "\n"


def main():
    text = generate()
    if "--check" in sys.argv[1:]:
        old = open(OUT, encoding="utf-8").read() if os.path.exists(OUT) else ""
        if old != text:
            print("python-stubs: {} is not what the module's signatures give; run scripts/python-stubs.py".format(OUT))
            return 1
        return 0
    with open(OUT, "w", encoding="utf-8") as f:
        f.write(text)
    print("wrote " + OUT)
    return 0


if __name__ == "__main__":
    sys.exit(main())
