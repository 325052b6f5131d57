#!/usr/bin/env python3
"""The longest product files and functions (issue 24's limits: no file over 500 lines, no
function over 120). Product code: every .cpp/.hpp/.h outside tests/, bench/, fuzz/ and build
folders. A function is a brace block opened after a parameter list `)` (with its qualifiers)
that is not a control statement, a lambda or an initializer: a scanner, not a compiler, so a
figure is a place to look. Prints the ten longest of each and exits 1 when a limit is broken.

  scripts/code-size.py [--root DIR] [--top N] [--max-file 500] [--max-function 120]
"""
import argparse
import os
import re
import sys

PRODUCT_DIRS = ["backends", "components", "cli", "deployment", "gateway_redis", "gateway_ros2", "ground", "libs", "idl"]
CONTROL = {"if", "for", "while", "switch", "catch", "return", "sizeof", "decltype", "alignof", "static_assert", "defined"}


def strip(text):
    """Comments and string/char literals blanked (newlines kept), so braces in them do not count."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("\n" * text.count("\n", i, j))
            i = j
        elif text.startswith('R"', i):
            m = re.match(r'R"([^(\s]*)\(', text[i:])
            if not m:
                out.append(c)
                i += 1
                continue
            end = ")" + m.group(1) + '"'
            j = text.find(end, i + m.end())
            j = n if j < 0 else j + len(end)
            out.append('""' + "\n" * text.count("\n", i, j))
            i = j
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(c + c)
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def functions(path, text):
    s = strip(text)
    line_of = []
    line = 1
    for ch in s:
        line_of.append(line)
        if ch == "\n":
            line += 1
    found = []
    stack = []  # (index of '{', is_function, name)
    for i, ch in enumerate(s):
        if ch == "{":
            head = s[max(0, i - 400):i]
            is_fn, name = False, ""
            m = re.search(r"\)\s*(?:const|noexcept|override|final|mutable|->\s*[\w:<>,\s*&]+|\s)*$", head)
            if m:
                # the matching '(' of that ')'
                j, depth = len(head[:m.start()]), 0
                k = j
                while k >= 0:
                    if head[k] == ")":
                        depth += 1
                    elif head[k] == "(":
                        depth -= 1
                        if depth == 0:
                            break
                    k -= 1
                before = head[:k].rstrip() if k > 0 else ""
                w = re.search(r"([~\w:]+)\s*$", before)
                if w and not before.endswith("]") and w.group(1).split("::")[-1] not in CONTROL:
                    is_fn, name = True, w.group(1)
            stack.append((i, is_fn, name))
        elif ch == "}" and stack:
            start, is_fn, name = stack.pop()
            if is_fn and not any(f for _, f, _ in stack):  # outermost function only (lambdas inside count with it)
                found.append((line_of[i] - line_of[start] + 1, f"{path}:{line_of[start]}", name))
    return found


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--root", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    ap.add_argument("--top", type=int, default=10)
    ap.add_argument("--max-file", type=int, default=500)
    ap.add_argument("--max-function", type=int, default=120)
    a = ap.parse_args()
    root = os.path.abspath(a.root)
    files, funcs = [], []
    for d in PRODUCT_DIRS:
        for dirpath, dirnames, filenames in os.walk(os.path.join(root, d)):
            dirnames[:] = [x for x in dirnames if x not in ("node_modules", "build", "gen")]
            for f in filenames:
                if not f.endswith((".cpp", ".hpp", ".h")):
                    continue
                p = os.path.join(dirpath, f)
                rel = os.path.relpath(p, root)
                text = open(p, encoding="utf-8", errors="replace").read()
                files.append((text.count("\n"), rel))
                funcs.extend(functions(rel, text))
    files.sort(reverse=True)
    funcs.sort(reverse=True)
    print(f"product files: {len(files)}, functions: {len(funcs)}")
    print(f"the {a.top} longest files (lines):")
    for n, p in files[: a.top]:
        print(f"  {n:5d}  {p}")
    print(f"the {a.top} longest functions (lines):")
    for n, p, name in funcs[: a.top]:
        print(f"  {n:5d}  {p}  {name}")
    over_files = sum(1 for n, _ in files if n > a.max_file)
    over_funcs = sum(1 for n, _, _ in funcs if n > a.max_function)
    print(f"files over {a.max_file} lines: {over_files}; functions over {a.max_function} lines: {over_funcs}")
    return 1 if over_files or over_funcs else 0


if __name__ == "__main__":
    sys.exit(main())
