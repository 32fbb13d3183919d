#!/usr/bin/env python3
"""Fails when the test binary holds a test that no ctest entry runs.

usage: check_registration.py TEST_BINARY FILTER_FILE
FILTER_FILE has one gtest filter pattern per line: the --gtest_filter of each ctest entry, as
tests/CMakeLists.txt registered them.
"""
import fnmatch
import subprocess
import sys


def listed_tests(binary):
    out = subprocess.run([binary, "--gtest_list_tests"], check=True, capture_output=True, text=True).stdout
    suite, names = None, []
    for line in out.splitlines():
        if not line.strip():
            continue
        if not line.startswith(" "):
            suite = line.split("#")[0].strip()  # "Collisions/Serial." (typed) or "Analysis."
        else:
            names.append(suite + line.split("#")[0].strip())
    return names


def main():
    binary, filter_file = sys.argv[1], sys.argv[2]
    with open(filter_file) as f:
        patterns = [line.strip() for line in f if line.strip()]
    tests = listed_tests(binary)
    orphans = [t for t in tests if not any(fnmatch.fnmatchcase(t, p) for p in patterns)]
    for t in orphans:
        print(f"{t}: no ctest entry runs it (its suite is not a TEST/TEST_F/TYPED_TEST_SUITE at the start of a line "
              f"in a source of bagnold_tests)")
    print(f"{len(tests)} tests in {binary}, {len(patterns)} ctest filters, {len(orphans)} run by none")
    return 1 if orphans or not tests else 0


if __name__ == "__main__":
    sys.exit(main())
