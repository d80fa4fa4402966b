#!/usr/bin/env python3
"""The longest production functions of the Rust sources, with their lengths in lines; with
`--max N`, a check that none is longer than N lines (exit 1 naming each one that is).

Usage: scripts/fn-lengths.py [N]            the N longest (default 15)
       scripts/fn-lengths.py --max 80       the house rule, run by .ci/run

A function runs from its `fn` line to the line of its closing brace. The scan knows string
literals (also raw and multi-line ones), char literals, lifetimes and comments, so braces
inside them do not count. Code under `#[cfg(test)]` (test modules and test-only functions) is
left out: the rule is for production code. `FLAT_TABLES` lists the functions allowed past
the limit because they are one flat table (one line per entry, no logic to follow).
"""

import pathlib
import re
import sys

ROOTS = ["src", "crates/lumberjack-core/src"]
FN = re.compile(r"^\s*(pub(\([^)]*\))?\s+)?(const\s+)?(async\s+)?(unsafe\s+)?fn\s+(\w+)")

# (path, function): one registration per metric, in the order `/metrics` prints them.
FLAT_TABLES = {("src/service/metrics.rs", "new")}


class Lexer:
    """Strips literals and comments from lines, carrying multi-line state between them."""

    def __init__(self):
        self.in_str = None  # None, '"' or the closing of a raw string ('"##')
        self.block_comments = 0

    def code(self, line):
        out = []
        i, n = 0, len(line)
        while i < n:
            if self.block_comments:
                if line.startswith("*/", i):
                    self.block_comments -= 1
                    i += 2
                elif line.startswith("/*", i):
                    self.block_comments += 1
                    i += 2
                else:
                    i += 1
                continue
            if self.in_str is not None:
                if self.in_str == '"':
                    if line[i] == "\\":
                        i += 2
                        continue
                    if line[i] == '"':
                        self.in_str = None
                    i += 1
                elif line.startswith(self.in_str, i):
                    i += len(self.in_str)
                    self.in_str = None
                else:
                    i += 1
                continue
            c = line[i]
            if line.startswith("//", i):
                break
            if line.startswith("/*", i):
                self.block_comments += 1
                i += 2
                continue
            raw = re.match(r'b?r(#*)"', line[i:])
            if raw and (i == 0 or not (line[i - 1].isalnum() or line[i - 1] == "_")):
                self.in_str = '"' + raw.group(1)
                i += raw.end()
                out.append('""')
                continue
            if c == '"':
                self.in_str = '"'
                i += 1
                out.append('""')
                continue
            ch = re.match(r"'(\\.[^']*|[^'\\])'", line[i:])
            if c == "'" and ch:
                i += ch.end()
                out.append("''")
                continue
            out.append(c)
            i += 1
        return "".join(out)


def functions(path):
    lines = path.read_text().splitlines()
    lexer = Lexer()
    out = []
    skip_depth = None  # brace depth at which a #[cfg(test)] item started
    depth = 0
    pending_test = False
    pending_fn = None  # a `fn` whose body has not opened yet (multi-line signatures)
    stack = []  # (name, start line, depth at start)
    for i, raw in enumerate(lines, 1):
        line = lexer.code(raw)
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
            out.append((i - start + 1, str(path), start, name))
    return out


def main():
    args = sys.argv[1:]
    found = []
    for root in ROOTS:
        for path in sorted(pathlib.Path(root).rglob("*.rs")):
            found.extend(functions(path))
    found.sort(reverse=True)
    if args[:1] == ["--max"]:
        limit = int(args[1])
        over = [f for f in found if f[0] > limit and (f[1], f[3]) not in FLAT_TABLES]
        for length, path, line, name in over:
            print(f"{path}:{line}: `{name}` is {length} lines, over {limit}")
        print(f"fn-lengths: {len(over)} production function(s) over {limit} lines")
        sys.exit(1 if over else 0)
    n = int(args[0]) if args else 15
    for length, path, line, name in found[:n]:
        print(f"{length:4d}  {name:32s} {path}:{line}")


if __name__ == "__main__":
    main()
