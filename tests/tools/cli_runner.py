"""Running the `hexmesh` CLI from the end-to-end tests (tests/cli, tests/server), one place:

    from cli_runner import run_cli
    r = run_cli(cli, ["mesh", "model.json", "--local"], timeout=600)
    r.returncode, r.stdout, r.stderr, r.seconds

The command line, the exit code and the time, and stderr (its last `stderr_tail`
characters) are printed unless quiet, so a failing ctest log shows what ran.
"""
import subprocess
import time


def run_cli(cli, args, timeout=600, env=None, quiet=False, stderr_tail=None, digits=1, cwd=None):
    """Runs `cli args...` with no stdin (in `cwd` when given); returns the CompletedProcess
    with .seconds added."""
    t0 = time.time()
    r = subprocess.run([cli, *args], capture_output=True, text=True, timeout=timeout,
                       stdin=subprocess.DEVNULL, env=env, cwd=cwd)
    r.seconds = time.time() - t0
    if not quiet:
        print(f"$ hexmesh {' '.join(args)}\n  -> exit {r.returncode} in {r.seconds:.{digits}f} s", flush=True)
        err = r.stderr.strip()
        if stderr_tail is not None:
            err = err[-stderr_tail:]
        if err:
            print("  stderr: " + err.replace("\n", "\n          "), flush=True)
    return r
