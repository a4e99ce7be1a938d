#!/usr/bin/env python3
"""Lists functions longer than a limit (default 80 lines) in C++ sources.

A heuristic, not a parser: a function starts at a line that opens a brace
after a signature (a line ending in '{' whose statement has a '(' and is not
a control statement, class, namespace or initializer), and ends at the
matching brace; strings, characters and comments are skipped when counting
braces. Lambdas and local classes count towards the enclosing function.
A function whose body carries a comment "long-function: <reason>" is listed
apart, as excused.

  scripts/long-functions.py [--limit N] [PATH ...]   (default: the modules)
Exits 1 when an unexcused function is over the limit.
"""
import argparse
import os
import re
import sys

MODULES = ["core", "calib", "capture", "reconstruct", "simulators", "apps"]
NOT_FUNCTION = re.compile(r"^\s*(if|for|while|switch|do|else|try|catch|namespace|class|struct|enum|union|extern)\b")


def strip_code(text):
    """Text with string/char literals and comments blanked (newlines kept)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("".join(ch if ch == "\n" else " " for ch in text[i:j]))
            i = j
        elif text.startswith('R"', i):
            m = re.match(r'R"([^(\s]*)\(', text[i:])
            if not m:
                out.append(c)
                i += 1
                continue
            end = ")" + m.group(1) + '"'
            j = text.find(end, i)
            j = n if j < 0 else j + len(end)
            out.append("".join(ch if ch == "\n" else " " for ch in text[i:j]))
            i = j
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            out.append(" " * (min(j + 1, n) - i))
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def functions(path):
    raw = open(path, encoding="utf-8", errors="replace").read()
    code = strip_code(raw)
    lines = code.split("\n")
    raw_lines = raw.split("\n")
    results = []
    depth = 0
    scope = []  # per open brace: function start line or None
    statement = ""
    for number, line in enumerate(lines, 1):
        if line.lstrip().startswith("#"):  # preprocessor: not part of a signature
            statement = ""
            continue
        for ch in line:
            if ch == "{":
                sig = statement.strip()
                if "(" in sig and all(s is None for s in scope) and not NOT_FUNCTION.match(sig) \
                        and not re.search(r"=\s*$", sig) and not re.match(r"^\s*\[", sig):
                    is_function = True
                else:
                    is_function = False
                name = re.findall(r"([~\w:]+)\s*\(", sig)
                scope.append((number, name[0] if name else "?") if is_function else None)
                statement = ""
            elif ch == "}":
                if scope:
                    opened = scope.pop()
                    if opened is not None:
                        start, name = opened
                        body = "\n".join(raw_lines[start - 1:number])
                        results.append((start, number - start + 1, name, "long-function:" in body))
                statement = ""
            elif ch == ";":
                statement = ""
            else:
                statement += ch
        statement += " "
    return results


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--limit", type=int, default=80)
    parser.add_argument("paths", nargs="*")
    args = parser.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    paths = args.paths or [os.path.join(root, m) for m in MODULES]
    files = []
    for p in paths:
        if os.path.isdir(p):
            for d, _, names in os.walk(p):
                files += [os.path.join(d, f) for f in names if f.endswith((".cc", ".h"))]
        else:
            files.append(p)
    over = 0
    for f in sorted(files):
        for start, length, name, excused in functions(f):
            if length > args.limit:
                rel = os.path.relpath(f, root)
                print(f"{rel}:{start}: {name}: {length} lines{' (excused)' if excused else ''}")
                over += 0 if excused else 1
    print(f"{over} functions over {args.limit} lines without a reason", file=sys.stderr)
    return 1 if over else 0


if __name__ == "__main__":
    sys.exit(main())
