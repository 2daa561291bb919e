"""The tally and work folder every end-to-end case has (tests/cli, tests/server):

    class Case(CaseBase): ...
    c.check(ok, "what went wrong")   # counts, prints FAIL lines, returns ok
    c.path("x.json"), c.write_json("x.json", data_or_text)
"""
import json
import os


class CaseBase:
    def __init__(self, work):
        self.work = work
        self.passed = 0
        self.failed = []

    def check(self, ok, message):
        if ok:
            self.passed += 1
        else:
            self.failed.append(message)
            print(f"FAIL: {message}", flush=True)
        return ok

    def path(self, name):
        return os.path.join(self.work, name)

    def write_json(self, name, data):
        """Writes data (JSON-encoded, or a str as it is) to the work folder; returns the path."""
        p = self.path(name)
        with open(p, "w") as f:
            if isinstance(data, str):
                f.write(data)
            else:
                json.dump(data, f, indent=1)
        return p


def run_cases(cases, make_case, server_help=None):
    """The main() of an end-to-end test file: `--cli EXE [--server EXE] --work DIR CASE` (or
    `--list`); empties DIR, runs cases[CASE](make_case(cli, server, work)) and prints the tally.
    Returns the exit status: 0 when every check passed (and there was one)."""
    import argparse
    import shutil
    import subprocess
    ap = argparse.ArgumentParser()
    ap.add_argument("--cli", help="the hexmesh executable")
    if server_help:
        ap.add_argument("--server", help=server_help)
    ap.add_argument("--work", help="scratch directory (emptied first)")
    ap.add_argument("--list", action="store_true", help="print the case names")
    ap.add_argument("case", nargs="?")
    args = ap.parse_args()
    if args.list:
        print("\n".join(cases))
        return 0
    if args.case not in cases or not args.cli or not args.work:
        ap.error(f"need --cli, --work and one of: {', '.join(cases)}")
    shutil.rmtree(args.work, ignore_errors=True)
    os.makedirs(args.work)
    server = getattr(args, "server", None)
    c = make_case(os.path.abspath(args.cli), os.path.abspath(server) if server else None, os.path.abspath(args.work))
    try:
        cases[args.case](c)
    except subprocess.TimeoutExpired as e:
        c.check(False, f"timed out: {e}")
    print(f"{c.passed} passed, {len(c.failed)} failed")
    return 1 if c.failed or c.passed == 0 else 0
