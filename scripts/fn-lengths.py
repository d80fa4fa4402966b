#!/usr/bin/env python3
"""Lists the longest production functions of the Rust sources, with their lengths in lines.

Usage: scripts/fn-lengths.py [N]   (default: the 15 longest)

A function runs from its `fn` line to the line of its closing brace (braces in strings,
chars and comments are skipped). Code under `#[cfg(test)]` (test modules and test-only
functions) is left out: the house rule (functions rarely over 80 lines) is for production
code.
"""

import pathlib
import re
import sys

ROOTS = ["src", "crates/lumberjack-core/src"]
FN = re.compile(r"^\s*(pub(\([^)]*\))?\s+)?(const\s+)?(async\s+)?(unsafe\s+)?fn\s+(\w+)")


def strip(line):
    """The line without string/char literals and `//` comments (good enough for braces)."""
    line = re.sub(r'"(\\.|[^"\\])*"', '""', line)
    line = re.sub(r"'(\\.|[^'\\])'", "''", line)
    return line.split("//", 1)[0]


def functions(path):
    lines = path.read_text().splitlines()
    out = []
    skip_depth = None  # brace depth at which a #[cfg(test)] item started
    depth = 0
    pending_test = False
    pending_fn = None  # a `fn` whose body has not opened yet (multi-line signatures)
    stack = []  # (name, start line, depth at start)
    for i, raw in enumerate(lines, 1):
        line = strip(raw)
        if skip_depth is None and re.match(r"^\s*#\[cfg\(test\)\]", line):
            pending_test = True
            continue
        m = FN.match(line)
        opens, closes = line.count("{"), line.count("}")
        if pending_test and (opens or line.strip().endswith(";")):
            if opens:
                skip_depth = depth
            pending_test = False
        if skip_depth is None and m:
            pending_fn = (m.group(6), i, depth)
        if pending_fn is not None:
            if opens:
                stack.append(pending_fn)
                pending_fn = None
            elif line.rstrip().endswith(";"):
                pending_fn = None  # a declaration without a body
        depth += opens - closes
        if skip_depth is not None and depth <= skip_depth:
            skip_depth = None
        while stack and depth <= stack[-1][2]:
            name, start, _ = stack.pop()
            out.append((i - start + 1, f"{path}:{start}", name))
    return out


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 15
    found = []
    for root in ROOTS:
        for path in sorted(pathlib.Path(root).rglob("*.rs")):
            found.extend(functions(path))
    for length, where, name in sorted(found, reverse=True)[:n]:
        print(f"{length:4d}  {name:32s} {where}")


if __name__ == "__main__":
    main()
