"""A small interpreter for the Structured Text subset freqmap generates (tests only): ST -> Python classes.

It runs the generated function blocks so that the tests compare them with the Python runtime number by number,
beyond blark's parse. Supported: FUNCTION_BLOCK with VAR_INPUT / VAR_OUTPUT / VAR / VAR CONSTANT (scalars,
1-D and 2-D arrays, function-block instances), ``:=``, IF / ELSIF / ELSE, FOR, WHILE, RETURN, AND / OR / NOT / MOD,
``<>``, EXPT, SQRT, TRUNC, DINT_TO_REAL / DINT_TO_LREAL and calls of function-block instances with named inputs.
REAL is float32 (numpy scalars, NEP 50 keeps float32 arithmetic float32), LREAL float64. Anything else raises.
"""

from __future__ import annotations

import re

import numpy as np

_TYPES = {"LREAL": np.float64, "REAL": np.float32, "DINT": int, "BOOL": bool}
_COMMENT = re.compile(r"\(\*.*?\*\)", re.S)
_DECL = re.compile(r"(\w+)\s*:\s*(ARRAY\s*\[([^\]]*)\]\s*OF\s*)?(\w+)\s*(?::=\s*(.*))?;$")
_KEYWORDS = {"AND": "and", "OR": "or", "NOT": "not", "MOD": "%", "TRUE": "True", "FALSE": "False",
             "EXPT": "_expt", "TRUNC": "_trunc", "SQRT": "_sqrt", "DINT_TO_REAL": "_real32", "DINT_TO_LREAL": "_real64"}
_TOKEN = re.compile(r"\d+\.\d*(?:E[+-]?\d+)?|\d+|\w+|:=|<>|<=|>=|.", re.S)


def _literal(text: str, typ):
    text = text.strip()
    if text.startswith("["):
        return [typ(float(v)) if typ not in (int, bool) else typ(v) for v in text.strip("[]").split(",")]
    return {"TRUE": True, "FALSE": False}.get(text, None) if typ is bool else typ(float(text))


def _expr(tokens: list[str], names: set[str]) -> str:
    out, prev = [], ""
    for i, tok in enumerate(tokens):
        if i + 1 < len(tokens) and tokens[i + 1] == ":=":
            py = tok  # the callee's input named in a call
        elif tok in _KEYWORDS:
            py = _KEYWORDS[tok]
        elif re.fullmatch(r"[A-Za-z_]\w*", tok) and tok in names and prev != ".":
            py = "s." + tok
        elif tok == "<>":
            py = "!="
        elif tok == "=":
            py = "=="
        elif tok == ":=":
            py = "="  # named argument of a function-block call
        elif re.fullmatch(r"[A-Za-z_]\w*", tok) and prev != ".":
            raise ValueError(f"unknown name {tok!r}")
        else:
            py = tok
        out.append(py)
        prev = tok
    return " ".join(out).replace(" . ", ".").replace(". ", ".").replace(" .", ".")


def _tokens(text: str) -> list[str]:
    return [t for t in _TOKEN.findall(text) if not t.isspace()]


def _statements(body: str) -> list[str]:
    """Statements and block keywords one per item (a statement may span lines)."""
    items, buf = [], ""
    for line in body.splitlines():
        line = line.strip()
        if not line:
            continue
        buf = (buf + " " + line).strip()
        if buf.endswith((";", " THEN", " DO")) or buf == "ELSE":
            items.append(buf)
            buf = ""
    if buf:
        raise ValueError(f"unfinished statement {buf!r}")
    return items


def _compile_body(body: str, names: set[str], types: dict[str, type]) -> str:
    lines, ind = ["def body(s):"], 1
    for st in _statements(body):
        head = st.split()[0]
        if head in ("END_IF;", "END_FOR;", "END_WHILE;"):
            ind -= 1
            continue
        if head == "ELSE":
            lines.append("    " * (ind - 1) + "else:")
            continue
        if head in ("IF", "ELSIF", "WHILE"):
            cond = st[len(head):].rsplit(" THEN" if head != "WHILE" else " DO", 1)[0]
            kw = {"IF": "if", "ELSIF": "elif", "WHILE": "while"}[head]
            if head == "ELSIF":
                ind -= 1
            lines.append("    " * ind + f"{kw} {_expr(_tokens(cond), names)}:")
            ind += 1
            continue
        if head == "FOR":
            m = re.fullmatch(r"FOR (\w+) := (.*) TO (.*) DO", st)
            lo, hi = (_expr(_tokens(x), names) for x in m.group(2, 3))
            lines.append("    " * ind + f"for s.{m.group(1)} in range(int({lo}), int({hi}) + 1):")
            ind += 1
            continue
        if st == "RETURN;":
            lines.append("    " * ind + "return")
            continue
        if ":=" in st and re.match(r"[\w\[\], ]+:=", st):
            target, value = st[:-1].split(":=", 1)
            base = target.split("[")[0].strip()
            cast = {np.float32: "_real32", np.float64: "_real64"}.get(types.get(base), "")
            lines.append("    " * ind + f"{_expr(_tokens(target), names)} = {cast}({_expr(_tokens(value), names)})")
            continue
        m = re.fullmatch(r"(\w+)\((.*)\);", st)  # a function-block call
        if m and m.group(1) in names:
            lines.append("    " * ind + f"s.{m.group(1)}({_expr(_tokens(m.group(2)), names)})")
            continue
        raise ValueError(f"unsupported statement {st!r}")
    return "\n".join(lines + ["    " * ind + "pass"])


def _expt(x, e):
    return x ** e


def _sqrt(x):
    return np.sqrt(x)


def _trunc(x):
    return int(x)


def _real32(x):
    return np.float32(x) if not isinstance(x, bool) else x


def _real64(x):
    return np.float64(x) if not isinstance(x, bool) else x


def load(source: str) -> dict[str, type]:
    """Function-block classes of an ST source, by name; instantiate and call with keyword inputs."""
    text = _COMMENT.sub("", source)
    blocks = re.findall(r"FUNCTION_BLOCK (\w+)(.*?)END_FUNCTION_BLOCK", text, re.S)
    classes: dict[str, type] = {}
    for name, content in blocks:
        decls, body = [], content
        for m in re.finditer(r"(VAR_INPUT|VAR_OUTPUT|VAR CONSTANT|VAR)\n(.*?)END_VAR\n", content, re.S):
            for line in m.group(2).splitlines():
                if line.strip():
                    d = _DECL.fullmatch(line.strip())
                    if d is None:
                        raise ValueError(f"{name}: unsupported declaration {line!r}")
                    decls.append((m.group(1), *d.groups()))
            body = body.replace(m.group(0), "", 1)
        names = {d[1] for d in decls}
        types = {d[1]: _TYPES.get(d[4]) for d in decls}
        inputs = [d[1] for d in decls if d[0] == "VAR_INPUT"]
        env = {"_expt": _expt, "_trunc": _trunc, "_sqrt": _sqrt, "_real32": _real32, "_real64": _real64, "np": np}
        exec(_compile_body(body, names, types), env)  # noqa: S102 - test helper, our own generated code
        classes[name] = _make_class(name, decls, inputs, env["body"], classes)
    return classes


def _make_class(name, decls, inputs, body, classes):
    def init(self):
        for _sec, var, arr, dims, typ, init_text in decls:
            if typ in classes:
                setattr(self, var, classes[typ]())
                continue
            t = _TYPES[typ]
            if arr:
                shape = [int(b.split("..")[1]) - int(b.split("..")[0]) + 1 for b in dims.split(",")]
                dtype = {int: np.int64, bool: np.bool_}.get(t, t)
                value = np.zeros(shape, dtype=dtype)
                if init_text:
                    value = np.array(_literal(init_text, t), dtype=dtype).reshape(shape)
            else:
                value = _literal(init_text, t) if init_text else t(0)
            setattr(self, var, value)

    def call(self, **kw):
        for k, v in kw.items():
            if k not in inputs:
                raise ValueError(f"{name}: {k} is not an input")
            old = getattr(self, k)
            setattr(self, k, type(old)(v) if not isinstance(old, bool) else bool(v))
        body(self)
        return self

    return type(name, (), {"__init__": init, "__call__": call})
