#!/usr/bin/env python3
"""Fails when a function in the given folders is longer than --max lines (issue 12: none in
processing/ over 150). A function is a brace block opened at namespace or class scope after a
header with a parameter list; its length runs from the header's first line to the closing
brace. Comments, strings and preprocessor lines are skipped when matching braces.

Usage: tools/check-function-length.py [--max N] [--report] DIR...
"""
import argparse
import pathlib
import re
import sys

SCOPE_WORDS = re.compile(r"^\s*(template\s*<.*>\s*)?(namespace|struct|class|union|enum|extern)\b")


def strip(text):
    """Comments, string and character literals blanked (newlines kept), preprocessor lines blank."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("\n" * text.count("\n", i, j))
            i = j
        elif c == '"' or c == "'":
            if c == '"' and i > 0 and text[i - 1] == "R":  # raw string R"delim(...)delim"
                k = text.find("(", i)
                delim = text[i + 1:k]
                j = text.find(")" + delim + '"', k)
                j = n if j < 0 else j + len(delim) + 2
            else:
                j = i + 1
                while j < n and text[j] != c:
                    j += 2 if text[j] == "\\" else 1
                j += 1
            out.append(c + "\n" * text.count("\n", i, j) + c)
            i = j
        else:
            out.append(c)
            i += 1
    lines = "".join(out).split("\n")
    return "\n".join("" if l.lstrip().startswith("#") else l for l in lines)


def functions(path):
    text = strip(path.read_text(errors="replace"))
    stack = []  # (kind, header line)
    header_start, header = None, ""
    line = 1
    for c in text:
        if c == "\n":
            line += 1
            header += " "
            continue
        if c == "{":
            enclosing = stack[-1][0] if stack else "ns"
            h = header.strip()
            if enclosing in ("ns", "class") and SCOPE_WORDS.match(h):
                kind = "ns" if re.match(r"^\s*(namespace|extern)\b", h) else "class"
            elif enclosing in ("ns", "class") and ")" in h and "=" not in h.split("(")[0]:
                kind = "func"
            else:
                kind = "block"
            stack.append((kind, header_start or line, h))
            header_start, header = None, ""
        elif c == "}":
            if stack:
                kind, start, h = stack.pop()
                if kind == "func":
                    yield start, line, h
            header_start, header = None, ""
        elif c == ";":
            header_start, header = None, ""
        else:
            if header_start is None and not c.isspace():
                header_start = line
            header += c


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--max", type=int, default=150)
    ap.add_argument("--report", action="store_true", help="print the ten longest functions")
    ap.add_argument("dirs", nargs="+")
    a = ap.parse_args()
    found, too_long = [], []
    for d in a.dirs:
        for p in sorted(pathlib.Path(d).rglob("*")):
            if p.suffix not in (".cpp", ".hpp", ".h", ".cc"):
                continue
            for start, end, h in functions(p):
                n = end - start + 1
                name = re.sub(r"\s+", " ", h.split("(")[0]).strip().split(" ")[-1]
                found.append((n, f"{p}:{start}: {name}"))
                if n > a.max:
                    too_long.append((n, f"{p}:{start}: {name}"))
    if a.report:
        for n, where in sorted(found, reverse=True)[:10]:
            print(f"{n:5d}  {where}")
    for n, where in sorted(too_long, reverse=True):
        print(f"{where}: {n} lines (limit {a.max})", file=sys.stderr)
    print(f"{len(found)} functions, longest {max(found)[0] if found else 0} lines, {len(too_long)} over {a.max}")
    return 1 if too_long else 0


if __name__ == "__main__":
    sys.exit(main())
