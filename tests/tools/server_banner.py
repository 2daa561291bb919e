"""Reading hexmesh-server's start-up lines from its stdout (tests/server, bench/load_test.py).

The server prints "metrics on ADDR" and "health on ADDR" (when asked for those ports) and
then "listening on ADDR" once it serves. read_banner() waits for that last line (or the end
of stdout) and returns the addresses, keyed "metrics", "health" and "listening" (None when
not printed). stdout keeps being drained by a daemon thread afterwards, so the server never
blocks on a full pipe.
"""
import threading

_KEYS = {"metrics on ": "metrics", "health on ": "health", "listening on ": "listening"}


def read_banner(proc, timeout):
    lines = []
    got = threading.Event()

    def read_stdout():
        for line in proc.stdout:
            lines.append(line)
            if line.startswith("listening on "):
                got.set()
        got.set()

    threading.Thread(target=read_stdout, daemon=True).start()
    got.wait(timeout)
    found = dict.fromkeys(_KEYS.values())
    for line in list(lines):
        for prefix, key in _KEYS.items():
            if line.startswith(prefix):
                found[key] = line.split()[-1]
    return found
