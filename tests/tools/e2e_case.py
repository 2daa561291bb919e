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
