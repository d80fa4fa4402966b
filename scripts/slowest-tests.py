#!/usr/bin/env python3
"""Prints the slowest tests of a cargo-nextest run from its JUnit report.

    scripts/slowest-tests.py target/nextest/default/junit.xml [N]

N (10) tests, slowest first, with their time and outcome; then the run's total test time.
A test's time leaves out what it spent queueing for the solve lock (the line
"solve lock: waited S s" it prints, tests/it/common/timing.rs), when its output is in the
report (.config/nextest.toml stores it).
"""
import re
import sys
import xml.etree.ElementTree as ET

LOCK_WAIT = re.compile(r"solve lock: waited ([0-9.]+) s")


def waited_s(case: ET.Element) -> float:
    """Seconds the test queued for the solve lock, from its captured output."""
    text = "".join(e.text or "" for e in case.iter() if e.tag in ("system-out", "system-err"))
    return sum(float(m) for m in LOCK_WAIT.findall(text))


def main() -> int:
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    path = sys.argv[1]
    count = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        print(f"slowest-tests: no report at {path}: {e}", file=sys.stderr)
        return 1
    cases = []
    for case in root.iter("testcase"):
        outcome = "ok"
        if case.find("failure") is not None or case.find("error") is not None:
            outcome = "FAILED"
        elif case.find("skipped") is not None:
            outcome = "skipped"
        took = float(case.get("time", "0")) - waited_s(case)
        cases.append((max(took, 0.0), case.get("name", "?"), outcome))
    cases.sort(reverse=True)
    total = sum(t for t, _, _ in cases)
    print(f"slowest {min(count, len(cases))} of {len(cases)} tests ({path}):")
    for t, name, outcome in cases[:count]:
        print(f"  {t:8.2f} s  {outcome:7}  {name}")
    print(f"  {total:8.2f} s  in all (test time summed over the tests, not wall clock)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
