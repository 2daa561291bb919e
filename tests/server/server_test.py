#!/usr/bin/python3
"""End-to-end tests of hexmesh-server, driven by clients, one case per ctest test:

    server_test.py --cli build/client/hexmesh --server build/server/hexmesh-server \
                   --work DIR CASE

Every case starts its own hexmesh-server processes on free loopback ports (--listen
127.0.0.1:0; the server prints the port it bound) and drives them with the `hexmesh` CLI
(--server) or a Python client whose stubs are generated from proto/ at test time
(python3-grpcio, python3-grpc-tools). Each case is bounded (timeouts on every process).
Prints "N passed, M failed" and exits non-zero when a check fails.
"""
import argparse
import concurrent.futures
import json
import os
import re
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", ".."))
PROTO = os.path.join(REPO, "proto")
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.join(REPO, "tests", "tools"))
from cli_runner import run_cli  # noqa: E402
from e2e_case import CaseBase  # noqa: E402
from server_banner import read_banner  # noqa: E402

EX_DATAERR, EX_BUDGET = 65, 72
CALL = 64  # + the gRPC status code
INVALID_ARGUMENT, DEADLINE_EXCEEDED, RESOURCE_EXHAUSTED, UNAVAILABLE = 3, 4, 8, 14


# -- models -----------------------------------------------------------------------------

def pt(x, y, z):
    return {"x": x, "y": y, "z": z}


def model(name, base=20, size=3.0, radius=30, extra=(), chunk_bytes=0):
    """An air box with an iron block, an L-shaped coil prism and one bubble."""
    m = {
        "name": name,
        "domain": {"box": {"min": pt(0, 0, 0), "max": pt(200, 200, 160)}, "material": 1, "name": "air"},
        "bodies": [
            {"name": "iron", "material": 2, "box": {"min": pt(40, 50, 50), "max": pt(90, 100, 90)}},
            {"name": "coil", "material": 3, "prism": {"axis": "Z", "low": 60, "high": 100, "outline": [
                {"u": 120, "v": 110}, {"u": 160, "v": 110}, {"u": 160, "v": 130},
                {"u": 140, "v": 130}, {"u": 140, "v": 150}, {"u": 120, "v": 150}]}},
            *extra],
        "density": {"baseSize": base,
                    "bubbles": [{"center": pt(65, 75, 70), "radius": radius, "size": size}],
                    "maxElements": 20000000},
    }
    if chunk_bytes:
        m["chunkBytes"] = chunk_bytes
    return m


FOIL = {"name": "foil", "material": 4, "box": {"min": pt(10, 10, 10), "max": pt(30, 30, 10.2)}}
SMALL = model("small")                                   # ~88k hexes, 0.1 s
THIN = model("thin", extra=[FOIL])                       # lost volume: a warning
TINY = [model(f"tiny{i}", base=b, size=6.0, radius=20) for i, b in enumerate((20, 17, 15, 13))]
BIG = model("big", base=10, size=1.2, radius=56, chunk_bytes=256 * 1024)  # ~1.3M hexes, > 50 MB
LONG = model("long", base=10, size=1.2, radius=85)       # ~3M hexes, a few seconds


# -- harness ----------------------------------------------------------------------------

class Server:
    """A hexmesh-server process on a free loopback port."""

    def __init__(self, case, *args, name="server"):
        self.case = case
        self.log_path = case.path(f"{name}.log")
        self.log_file = open(self.log_path, "w")
        cmd = [case.server_bin, "--listen", "127.0.0.1:0", *args]
        print(f"$ {' '.join(cmd)}", flush=True)
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=self.log_file, text=True,
                                     stdin=subprocess.DEVNULL)
        banner = read_banner(self.proc, timeout=15)
        self.addr = banner["listening"]
        self.metrics = banner["metrics"]
        self.health = banner["health"]  # --health-listen's bound address
        if self.addr is None:
            self.proc.kill()
            raise RuntimeError(f"{name} did not start: {self.log()}")
        self.idle_kb = self.status_kb("VmRSS")
        print(f"  {name} at {self.addr}, pid {self.proc.pid}, {self.idle_kb} kB idle", flush=True)

    def log(self):
        if not self.log_file.closed:
            self.log_file.flush()
        with open(self.log_path) as f:
            return f.read()

    def call_lines(self):
        return [line for line in self.log().splitlines() if " call " in line or '"msg":"call"' in line]

    def status_kb(self, key):
        with open(f"/proc/{self.proc.pid}/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
        return 0

    def stop(self, sig=signal.SIGTERM, timeout=40):
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            rc = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            rc = "killed after timeout"
        self.log_file.close()
        return rc


class Case(CaseBase):
    def __init__(self, args):
        super().__init__(args.work)
        self.cli = args.cli
        self.server_bin = args.server
        self.servers = []

    def start_server(self, *args, name="server"):
        s = Server(self, *args, name=name)
        self.servers.append(s)
        return s

    def run(self, args, timeout=120, env=None, quiet=False):
        return run_cli(self.cli, args, timeout=timeout, env=env, quiet=quiet, stderr_tail=2000, digits=2)

    def start(self, args):
        """A CLI process in the background, stderr piped (for --progress json)."""
        print(f"$ hexmesh {' '.join(args)} &", flush=True)
        return subprocess.Popen([self.cli, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, stdin=subprocess.DEVNULL)

    def wait_for_progress(self, proc, stages, timeout=30):
        """Reads --progress json events from proc's stderr until one of `stages` shows."""
        deadline = time.time() + timeout
        while time.time() < deadline:
            ready, _, _ = select.select([proc.stderr], [], [], 0.2)
            if not ready:
                if proc.poll() is not None:
                    return None
                continue
            line = proc.stderr.readline()
            if not line:
                return None
            try:
                event = json.loads(line)
            except ValueError:
                continue
            if event.get("event") == "progress" and event.get("stage") in stages:
                return event
        return None

    def same_files(self, a, b, what):
        with open(a, "rb") as fa, open(b, "rb") as fb:
            da, db = fa.read(), fb.read()
        return self.check(da == db, f"{what}: {os.path.basename(a)} ({len(da)} bytes) and "
                                    f"{os.path.basename(b)} ({len(db)} bytes) differ")

    def cleanup(self):
        for s in self.servers:
            if s.proc.poll() is None:
                s.stop(signal.SIGTERM, timeout=20)


def stats_without_times(path):
    with open(path) as f:
        r = json.load(f)
    r["stage_seconds"] = [s["stage"] for s in r.get("stage_seconds", [])]
    return r


def table_without_times(text, paths):
    """The quality table with the seconds and file names left out."""
    out, skip = [], False
    for line in text.splitlines():
        if line == "stages (s)":
            skip = True
            continue
        if skip and line.startswith("  "):
            continue
        skip = False
        for p in paths:
            line = line.replace(p, "OUT")
        out.append(line)
    return "\n".join(out)


def proto_stubs(case):
    """Python stubs for hexmesh/v1 generated now, with Debian's grpc_tools, into a temp dir."""
    out = tempfile.mkdtemp(prefix="stubs.", dir=case.work)
    cmd = [sys.executable, "-m", "grpc_tools.protoc", f"-I{PROTO}", f"--python_out={out}",
           f"--grpc_python_out={out}", "hexmesh/v1/mesh.proto", "hexmesh/v1/mesh_service.proto"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    if r.returncode != 0:
        raise RuntimeError(f"grpc_tools.protoc failed: {r.stderr}")
    sys.path.insert(0, out)
    from hexmesh.v1 import mesh_pb2, mesh_service_pb2, mesh_service_pb2_grpc  # noqa: E402
    return mesh_pb2, mesh_service_pb2, mesh_service_pb2_grpc


def call_status_of(line):
    m = re.search(r"status=(\w+)", line) or re.search(r'"status":"(\w+)"', line)
    return m.group(1) if m else None


def log_time(line):
    """The wall-clock time (epoch seconds) of a text log line's '%Y-%m-%d %H:%M:%S.%e' stamp."""
    m = re.match(r"(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d)\.(\d{3})", line)
    if not m:
        return None
    return time.mktime(time.strptime(m.group(1), "%Y-%m-%d %H:%M:%S")) + int(m.group(2)) / 1000.0


# -- cases ------------------------------------------------------------------------------

def case_remote_equals_local(c):
    """The same request meshed remotely and locally: byte-identical files, the same stats."""
    s = c.start_server()
    for m in (SMALL, THIN):
        name = m["name"]
        mp = c.write_json(f"{name}.json", m)
        outs = {}
        for mode, flag in (("local", ["--local"]), ("remote", ["--server", s.addr])):
            files = [c.path(f"{name}.{mode}{ext}") for ext in (".msh", ".vtu", ".inp")]
            stats = c.path(f"{name}.{mode}.stats.json")
            args = ["mesh", mp, *flag, "--stats-json", stats]
            for f in files:
                args += ["-o", f]
            r = c.run(args)
            c.check(r.returncode == 0, f"{name} {mode}: exit {r.returncode}")
            rb = c.run(["mesh", mp, *flag, "--binary", "-o", c.path(f"{name}.{mode}.bin.msh"), "-q"])
            c.check(rb.returncode == 0, f"{name} {mode} --binary: exit {rb.returncode}")
            outs[mode] = (files, stats, table_without_times(r.stdout, files + [stats]))
        for lf, rf in zip(outs["local"][0], outs["remote"][0]):
            c.same_files(lf, rf, f"{name} remote vs local")
        c.same_files(c.path(f"{name}.local.bin.msh"), c.path(f"{name}.remote.bin.msh"), f"{name} binary .msh")
        ls, rs = stats_without_times(outs["local"][1]), stats_without_times(outs["remote"][1])
        c.check(ls == rs, f"{name}: stats differ:\n{ls}\n{rs}")
        c.check(ls["hexes"] > 50000, f"{name}: only {ls['hexes']} hexes")
        c.check(outs["local"][2] == outs["remote"][2],
                f"{name}: quality tables differ:\n{outs['local'][2]}\n---\n{outs['remote'][2]}")
        if name == "thin":
            c.check(any("foil" in w for w in rs["warnings"]), f"thin: no lost-volume warning: {rs['warnings']}")

    # recognize both ways, edit the DRM, mesh it both ways
    mp = c.path("small.json")
    for mode, flag in (("local", ["--local"]), ("remote", ["--server", s.addr])):
        r = c.run(["recognize", mp, *flag, "-o", c.path(f"small.{mode}.drm.json")])
        c.check(r.returncode == 0, f"recognize {mode}: exit {r.returncode}")
    c.same_files(c.path("small.local.drm.json"), c.path("small.remote.drm.json"), "recognize")
    with open(c.path("small.local.drm.json")) as f:
        drm = json.load(f)
    drm["axes"][2]["divisions"][0] += 2
    dp = c.write_json("edited.drm.json", drm)
    for mode, flag in (("local", ["--local"]), ("remote", ["--server", s.addr])):
        r = c.run(["mesh", mp, *flag, "--drm", dp, "--binary", "-o", c.path(f"edited.{mode}.msh"), "-q"])
        c.check(r.returncode == 0, f"mesh --drm {mode}: exit {r.returncode}")
    c.same_files(c.path("edited.local.msh"), c.path("edited.remote.msh"), "mesh --drm")

    # $HEXMESH_SERVER picks the server when neither --local nor --server is given
    before = len(s.call_lines())
    env = dict(os.environ, HEXMESH_SERVER=s.addr)
    r = c.run(["mesh", mp, "--binary", "-o", c.path("small.env.msh"), "-q"], env=env)
    c.check(r.returncode == 0, f"$HEXMESH_SERVER: exit {r.returncode}")
    c.same_files(c.path("small.local.bin.msh"), c.path("small.env.msh"), "$HEXMESH_SERVER")
    c.check(len(s.call_lines()) == before + 1, "$HEXMESH_SERVER: the call did not reach the server")
    r = c.run(["mesh", mp, "--local", "--binary", "-o", c.path("small.env_local.msh"), "-q"], env=env)
    c.check(r.returncode == 0 and len(s.call_lines()) == before + 1, "--local with $HEXMESH_SERVER set went remote")
    c.check(s.stop() == 0, "server exit code")


def case_big_mesh(c):
    """A mesh over 50 MB reassembles from many chunks (chunkBytes 256 KiB) into the same file."""
    s = c.start_server("--log-level", "debug")
    mp = c.write_json("big.json", BIG)
    r = c.run(["mesh", mp, "--server", s.addr, "--binary", "-o", c.path("big.remote.msh"),
               "--stats-json", c.path("big.remote.stats.json"), "-q"])
    c.check(r.returncode == 0, f"remote: exit {r.returncode}")
    r = c.run(["mesh", mp, "--local", "--binary", "-o", c.path("big.local.msh"), "-q"])
    c.check(r.returncode == 0, f"local: exit {r.returncode}")
    c.same_files(c.path("big.local.msh"), c.path("big.remote.msh"), "big mesh")
    with open(c.path("big.remote.stats.json")) as f:
        st = json.load(f)
    mesh_bytes = 24 * st["nodes"] + 36 * st["hexes"] + 20 * st["boundary_quads"]
    print(f"  {st['hexes']} hexes, {st['nodes']} nodes: {mesh_bytes / 1e6:.1f} MB of mesh", flush=True)
    c.check(mesh_bytes > 50e6, f"the mesh is only {mesh_bytes / 1e6:.1f} MB")
    m = re.search(r"mesh streamed .*chunks=(\d+)", s.log())
    chunks = int(m.group(1)) if m else 0
    print(f"  streamed in {chunks} messages of <= 256 KiB", flush=True)
    c.check(chunks >= 200, f"only {chunks} chunks")
    c.check(s.stop() == 0, "server exit code")


def case_concurrent(c):
    """8 clients x 5 calls each at once, all served and all correct."""
    s = c.start_server("--max-concurrent", "4", "--max-queued", "4")
    refs = []
    for i, m in enumerate(TINY):
        mp = c.write_json(f"tiny{i}.json", m)
        ref = c.path(f"tiny{i}.ref.msh")
        r = c.run(["mesh", mp, "--local", "--binary", "-o", ref, "-q"])
        c.check(r.returncode == 0, f"local reference {i}: exit {r.returncode}")
        with open(ref, "rb") as f:
            refs.append((mp, f.read()))
    c.check(len(set(d for _, d in refs)) == len(refs), "the tiny models should give different meshes")

    def client(t):
        results = []
        for k in range(5):
            mp, data = refs[(t + k) % len(refs)]
            out = c.path(f"c{t}_{k}.msh")
            r = c.run(["mesh", mp, "--server", s.addr, "--binary", "-o", out, "-q"], quiet=True)
            same = False
            if r.returncode == 0:
                with open(out, "rb") as f:
                    same = f.read() == data
                os.remove(out)
            results.append((t, k, r.returncode, same, r.stderr.strip()))
        return results

    t0 = time.time()
    with concurrent.futures.ThreadPoolExecutor(max_workers=8) as pool:
        results = [x for rs in pool.map(client, range(8)) for x in rs]
    print(f"  40 calls from 8 clients in {time.time() - t0:.1f} s", flush=True)
    for t, k, rc, same, err in results:
        c.check(rc == 0 and same, f"client {t} call {k}: exit {rc}, same mesh {same}: {err}")
    ok_lines = [line for line in s.call_lines() if call_status_of(line) == "OK"]
    c.check(len(ok_lines) == 40, f"{len(ok_lines)} OK call lines in the server log, expected 40")
    c.check(s.stop() == 0, "server exit code")


def case_cancel(c):
    """Ctrl-C mid-stream cancels the call (exit 130), the core stops, the next call is served
    promptly by the only worker, and the memory is given back."""
    s = c.start_server("--max-concurrent", "1", "--max-queued", "1")
    # One worker gets the cores' fit attempts at once, at most 2 (--attempt-threads' default).
    m = re.search(r'attempt_threads[=":]+(\d+)', s.log())
    want = max(1, min(2, os.cpu_count() or 1))
    c.check(m is not None and int(m.group(1)) == want,
            f"attempt_threads in the listening line: {m.group(1) if m else None}, expected {want}")
    lp = c.write_json("long.json", LONG)
    sp = c.write_json("small.json", SMALL)
    # warm-up: the small call's own time
    r = c.run(["mesh", sp, "--server", s.addr, "-q"])
    alone = r.seconds
    p = c.start(["mesh", lp, "--server", s.addr, "-o", c.path("long.msh"), "--progress", "json"])
    ev = c.wait_for_progress(p, {"build"})
    c.check(ev is not None, "no 'build' progress event from the long call")
    t_cancel = time.time()
    p.send_signal(signal.SIGINT)
    try:
        rc = p.wait(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
        rc = "timeout"
    t_exit = time.time() - t_cancel
    print(f"  the client exited {rc} {t_exit:.2f} s after Ctrl-C", flush=True)
    c.check(rc == 130, f"cancelled client: exit {rc}, expected 130")
    c.check(not os.path.exists(c.path("long.msh")), "a cancelled call left an output file")
    r = c.run(["mesh", sp, "--server", s.addr, "-q"])
    next_served = time.time() - t_cancel
    c.check(r.returncode == 0, f"the next call: exit {r.returncode}")
    print(f"  next call done {next_served:.2f} s after the cancel (alone: {alone:.2f} s)", flush=True)
    c.check(next_served < 2.0 + alone, f"the next call took {next_served:.2f} s after the cancel")
    lines = s.call_lines()
    cancelled = [line for line in lines if call_status_of(line) == "CANCELLED"]
    c.check(len(cancelled) == 1, f"expected one CANCELLED call line: {lines}")
    if cancelled:
        stopped = log_time(cancelled[0]) - t_cancel
        print(f"  the server ended the cancelled call {stopped * 1000:.0f} ms after Ctrl-C", flush=True)
        c.check(stopped < 0.5, f"the core took {stopped:.2f} s to stop (target 0.2 s)")
    time.sleep(0.3)
    rss = s.status_kb("VmRSS")
    print(f"  server resident {rss} kB after the calls (idle at start {s.idle_kb} kB, "
          f"peak {s.status_kb('VmHWM')} kB)", flush=True)
    c.check(rss < s.idle_kb + 40000, f"server still holds {rss - s.idle_kb} kB after the cancelled call")
    c.check(s.stop() == 0, "server exit code")


def case_deadline(c):
    """--deadline shorter than the work: DEADLINE_EXCEEDED (exit 68), promptly, on a server
    and locally."""
    s = c.start_server()
    lp = c.write_json("long.json", LONG)
    r = c.run(["mesh", lp, "--server", s.addr, "--deadline", "0.5", "-o", c.path("long.msh"), "-q"])
    c.check(r.returncode == CALL + DEADLINE_EXCEEDED, f"exit {r.returncode}, expected 68")
    c.check("DEADLINE_EXCEEDED" in r.stderr, f"stderr: {r.stderr}")
    c.check(r.seconds < 2.5, f"the deadline of 0.5 s took {r.seconds:.2f} s")
    c.check(not os.path.exists(c.path("long.msh")), "output written after a deadline")
    time.sleep(0.5)
    lines = s.call_lines()
    c.check(any(call_status_of(line) == "DEADLINE_EXCEEDED" for line in lines), f"server log: {lines}")
    r = c.run(["health", "--server", s.addr])
    c.check(r.returncode == 0 and "SERVING" in r.stdout, f"health after a deadline: {r.returncode} {r.stdout}")
    sp = c.write_json("small.json", SMALL)
    r = c.run(["mesh", sp, "--server", s.addr, "--deadline", "60", "-q"])
    c.check(r.returncode == 0, f"a call with a long deadline: exit {r.returncode}")
    r = c.run(["mesh", lp, "--local", "--deadline", "0.5", "-o", c.path("long.local.msh"), "-q"])
    c.check(r.returncode == CALL + DEADLINE_EXCEEDED and r.seconds < 2.5,
            f"--local --deadline 0.5: exit {r.returncode} after {r.seconds:.2f} s")
    c.check(s.stop() == 0, "server exit code")


def case_invalid_argument(c):
    """Bad requests: INVALID_ARGUMENT naming the field, from the server (Python client and
    CLI), and exit 65 for a file the CLI can tell is invalid before calling."""
    s = c.start_server()
    bad_chunk = dict(SMALL, chunkBytes=100)
    mp = c.write_json("bad_chunk.json", bad_chunk)
    r = c.run(["mesh", mp, "--server", s.addr, "-q"])
    c.check(r.returncode == CALL + INVALID_ARGUMENT, f"chunkBytes 100: exit {r.returncode}, expected 67")
    c.check("INVALID_ARGUMENT" in r.stderr and "chunkBytes: 100" in r.stderr, f"stderr: {r.stderr}")

    inverted = json.loads(json.dumps(SMALL))
    inverted["bodies"][0]["box"]["max"]["x"] = 10  # min.x 40 > max.x 10
    ip = c.write_json("inverted.json", inverted)
    # The server logs a call once it has answered it, so the chunkBytes call's line may come
    # after its client has exited: wait for it before counting.
    deadline = time.time() + 10
    while not s.call_lines() and time.time() < deadline:
        time.sleep(0.05)
    before = len(s.call_lines())
    r = c.run(["mesh", ip, "--server", s.addr, "-q"])
    c.check(r.returncode == EX_DATAERR, f"invalid file with --server: exit {r.returncode}, expected 65")
    c.check("bodies[0].box" in r.stderr, f"stderr names the field: {r.stderr}")
    c.check(len(s.call_lines()) == before, "an invalid file was sent to the server")

    # The server's own check, straight from a Python client.
    import grpc
    from google.protobuf import json_format
    mesh_pb2, _, grpc_stubs = proto_stubs(c)
    request = json_format.Parse(json.dumps(inverted), mesh_pb2.MeshRequest())
    with grpc.insecure_channel(s.addr) as channel:
        stub = grpc_stubs.MeshServiceStub(channel)
        for method in ("Generate", "Recognize"):
            try:
                if method == "Generate":
                    list(stub.Generate(request, timeout=30))
                else:
                    stub.Recognize(request, timeout=30)
                c.check(False, f"{method} accepted an inverted box")
            except grpc.RpcError as e:
                print(f"  {method}: {e.code().name}: {e.details()}", flush=True)
                c.check(e.code() == grpc.StatusCode.INVALID_ARGUMENT, f"{method}: {e.code()}")
                c.check("bodies[0].box" in e.details() and "max.x" in e.details(), f"{method}: {e.details()}")
        no_shape = json.loads(json.dumps(SMALL))
        del no_shape["bodies"][0]["box"]
        request = json_format.Parse(json.dumps(no_shape), mesh_pb2.MeshRequest())
        try:
            list(stub.Generate(request, timeout=30))
            c.check(False, "Generate accepted a body without a shape")
        except grpc.RpcError as e:
            print(f"  no shape: {e.code().name}: {e.details()}", flush=True)
            c.check(e.code() == grpc.StatusCode.INVALID_ARGUMENT and "bodies[0]" in e.details(), e.details())
        # A quality target out of range, and a polish target not above the target (it would
        # do nothing): refused before any meshing.
        refused = [({"targetMinSj": 0.9}, "quality.targetMinSj: 0.9"),
                   ({"targetMinSj": 0.45, "polish": "POLISH_ALWAYS", "polishTargetMinSj": 0.4},
                    "quality.polishTargetMinSj: 0.4")]
        for quality, message in refused:
            request = json_format.Parse(json.dumps(dict(SMALL, quality=quality)), mesh_pb2.MeshRequest())
            try:
                list(stub.Generate(request, timeout=30))
                c.check(False, f"Generate accepted quality {quality}")
            except grpc.RpcError as e:
                print(f"  quality {quality}: {e.code().name}: {e.details()}", flush=True)
                c.check(e.code() == grpc.StatusCode.INVALID_ARGUMENT and message in e.details(), e.details())
    lines = s.call_lines()
    c.check(sum(call_status_of(line) == "INVALID_ARGUMENT" for line in lines) == 6, f"server log: {lines}")
    c.check(s.stop() == 0, "server exit code")


def case_resource_exhausted(c):
    """Over --max-elements: RESOURCE_EXHAUSTED at once, the memory never taken; a request over
    --max-request-bytes; a full pool (workers + queue) refusing at once."""
    s = c.start_server("--max-elements", "100000")
    lp = c.write_json("long.json", LONG)
    r = c.run(["mesh", lp, "--server", s.addr, "-o", c.path("long.msh"), "-q"])
    c.check(r.returncode == CALL + RESOURCE_EXHAUSTED, f"over --max-elements: exit {r.returncode}, expected 72")
    c.check("RESOURCE_EXHAUSTED" in r.stderr and "100000" in r.stderr, f"stderr: {r.stderr}")
    c.check(r.seconds < 1.5, f"refused after {r.seconds:.2f} s")
    hwm = s.status_kb("VmHWM")
    print(f"  server peak {hwm} kB (idle {s.idle_kb} kB) after refusing a 3M-hex request", flush=True)
    c.check(hwm < s.idle_kb + 30000, f"the server took {hwm - s.idle_kb} kB for a refused request")
    sp = c.write_json("small.json", SMALL)
    r = c.run(["mesh", sp, "--server", s.addr, "-q"])
    c.check(r.returncode == 0, f"under the cap: exit {r.returncode}")
    c.check(s.stop() == 0, "server exit code")

    s = c.start_server("--max-request-bytes", "1024", name="small_requests")
    big_request = dict(SMALL, name="x" * 4000)
    bp = c.write_json("big_request.json", big_request)
    r = c.run(["mesh", bp, "--server", s.addr, "-q"])
    c.check(r.returncode == CALL + RESOURCE_EXHAUSTED, f"over --max-request-bytes: exit {r.returncode}")
    r = c.run(["mesh", sp, "--server", s.addr, "-q"])
    c.check(r.returncode == 0, f"under --max-request-bytes: exit {r.returncode}")
    c.check(s.stop() == 0, "server exit code")

    s = c.start_server("--max-concurrent", "1", "--max-queued", "0", name="busy")
    p = c.start(["mesh", lp, "--server", s.addr, "--progress", "json"])
    c.check(c.wait_for_progress(p, {"validate", "recognize", "refine"}) is not None, "the long call did not start")
    r = c.run(["mesh", sp, "--server", s.addr, "-q"])
    c.check(r.returncode == CALL + RESOURCE_EXHAUSTED, f"a full pool: exit {r.returncode}, expected 72")
    c.check("busy" in r.stderr, f"stderr: {r.stderr}")
    c.check(r.seconds < 1.0, f"a full pool answered after {r.seconds:.2f} s")
    p.send_signal(signal.SIGINT)
    c.check(p.wait(timeout=10) == 130, "the long call was not cancelled")
    c.check(s.stop() == 0, "server exit code")


def case_sigterm(c):
    """SIGTERM during a call: health NOT_SERVING, new calls UNAVAILABLE, the call in flight
    finishes, the server exits 0."""
    s = c.start_server("--grace-seconds", "60")
    lp = c.write_json("long.json", LONG)
    sp = c.write_json("small.json", SMALL)
    r = c.run(["health", "--server", s.addr])
    c.check(r.returncode == 0 and "SERVING" in r.stdout, f"health: exit {r.returncode} {r.stdout}")
    p = c.start(["mesh", lp, "--server", s.addr, "--binary", "-o", c.path("long.msh"),
                 "--stats-json", c.path("long.stats.json"), "--progress", "json"])
    c.check(c.wait_for_progress(p, {"refine", "build"}) is not None, "the long call did not start")
    s.proc.send_signal(signal.SIGTERM)
    time.sleep(0.2)
    r = c.run(["health", "--server", s.addr])
    c.check(r.returncode == CALL + UNAVAILABLE and "NOT_SERVING" in r.stdout,
            f"health while draining: exit {r.returncode} {r.stdout}")
    r = c.run(["mesh", sp, "--server", s.addr, "-q"])
    c.check(r.returncode == CALL + UNAVAILABLE, f"a new call while draining: exit {r.returncode}, expected 78")
    c.check("UNAVAILABLE" in r.stderr, f"stderr: {r.stderr}")
    c.check(p.poll() is None, "the long call ended before the checks (make LONG longer)")
    try:
        out, err = p.communicate(timeout=120)
        rc = p.returncode
    except subprocess.TimeoutExpired:
        p.kill()
        rc, out = "timeout", ""
    c.check(rc == 0, f"the call in flight: exit {rc}")
    if rc == 0:
        with open(c.path("long.stats.json")) as f:
            st = json.load(f)
        c.check(st["hexes"] > 2000000, f"the call in flight made {st['hexes']} hexes")
    try:
        src = s.proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        src = "still running"
    c.check(src == 0, f"server exit {src}, expected 0")
    log = s.log()
    c.check("draining" in log and "stopped" in log, f"server log: {log[-2000:]}")
    statuses = [call_status_of(line) for line in s.call_lines()]
    # The CLI's retry policy (client/connection.h) tries UNAVAILABLE 5 times in all. The
    # attempts that reach the draining server are logged as UNAVAILABLE; once the server
    # has closed its listener a later attempt is refused before it reaches the server (CI
    # saw 4 of 5 logged once), so at least one and at most five are logged.
    c.check(statuses.count("OK") == 1 and 1 <= statuses.count("UNAVAILABLE") <= 5, f"calls: {statuses}")


def hex_volumes(np, xyz, hexes):
    """Exact volumes of trilinear hexes (2 x 2 x 2 Gauss points), canonical corner order."""
    corners = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                        [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=float)
    X = xyz[hexes]  # (H, 8, 3)
    g = 1.0 / np.sqrt(3.0)
    total = np.zeros(len(hexes))
    for p in np.array([[a, b, d] for a in (-g, g) for b in (-g, g) for d in (-g, g)]):
        f = 1.0 + corners * p  # (8, 3)
        dN = np.empty((8, 3))
        dN[:, 0] = corners[:, 0] * f[:, 1] * f[:, 2] / 8
        dN[:, 1] = corners[:, 1] * f[:, 0] * f[:, 2] / 8
        dN[:, 2] = corners[:, 2] * f[:, 0] * f[:, 1] / 8
        J = np.einsum("hci,cj->hij", X, dN)
        total += np.linalg.det(J)
    return total


def case_python_client(c):
    """A Python client (stubs generated from proto/ now) runs Generate, rebuilds the mesh from
    the stream and checks counts and volumes; Recognize; health and reflection on the port."""
    import grpc
    import numpy as np
    from google.protobuf import json_format
    mesh_pb2, _, grpc_stubs = proto_stubs(c)
    s = c.start_server()
    request = json_format.Parse(json.dumps(dict(SMALL, chunkBytes=65536)), mesh_pb2.MeshRequest())
    kinds = []
    header = quality = None
    xyz, hexes, material, quads, tags = [], [], [], [], []
    next_index = {"nodes": 0, "hexes": 0, "boundary": 0}
    biggest = 0
    last_progress = time.time()
    longest_gap = 0.0
    with grpc.insecure_channel(s.addr) as channel:
        stub = grpc_stubs.MeshServiceStub(channel)
        for ev in stub.Generate(request, timeout=60):
            kind = ev.WhichOneof("event")
            if not kinds or kinds[-1] != kind:
                kinds.append(kind)
            if kind in ("nodes", "hexes", "boundary"):
                biggest = max(biggest, ev.ByteSize())
                chunk = getattr(ev, kind)
                c.check(chunk.first_index == next_index[kind], f"{kind} chunk at {chunk.first_index}")
            if kind == "progress":
                now = time.time()
                longest_gap = max(longest_gap, now - last_progress)
                last_progress = now
            elif kind == "header":
                header = ev.header
            elif kind == "nodes":
                xyz.append(np.array(ev.nodes.xyz, dtype=float))
                next_index["nodes"] += len(ev.nodes.xyz) // 3
            elif kind == "hexes":
                hexes.append(np.array(ev.hexes.nodes, dtype=np.int64))
                material.append(np.array(ev.hexes.material, dtype=np.int32))
                next_index["hexes"] += len(ev.hexes.material)
            elif kind == "boundary":
                quads.append(np.array(ev.boundary.nodes, dtype=np.int64))
                tags.append(np.array(ev.boundary.tag, dtype=np.int32))
                next_index["boundary"] += len(ev.boundary.tag)
            elif kind == "quality":
                quality = ev.quality
        drm = stub.Recognize(request, timeout=30)

        # grpc.health.v1 and server reflection, as raw protobuf bytes (no generated stubs)
        health = channel.unary_unary("/grpc.health.v1.Health/Check")(b"", timeout=10)
        c.check(health == b"\x08\x01", f"health: {health!r}, expected SERVING")
        replies = channel.stream_stream("/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo")(
            iter([b"\x3a\x00"]), timeout=10)  # list_services = ""
        listing = b"".join(replies)
        for name in (b"hexmesh.v1.MeshService", b"grpc.health.v1.Health"):
            c.check(name in listing, f"reflection does not list {name}: {listing!r}")

    print(f"  events: {kinds}; largest chunk {biggest} bytes; longest wait between progress "
          f"events {longest_gap:.2f} s", flush=True)
    c.check(kinds[0] == "progress" and kinds[1:] == ["header", "nodes", "hexes", "boundary", "quality"],
            f"event order {kinds}")
    c.check(biggest <= 65536, f"a chunk of {biggest} bytes > chunkBytes 65536")
    xyz = np.concatenate(xyz).reshape(-1, 3)
    hexes = np.concatenate(hexes).reshape(-1, 8)
    material = np.concatenate(material)
    quads = np.concatenate(quads).reshape(-1, 4)
    tags = np.concatenate(tags)
    c.check(len(xyz) == header.node_count == quality.nodes, f"nodes {len(xyz)} {header.node_count}")
    c.check(len(hexes) == header.hex_count == quality.hexes, f"hexes {len(hexes)} {header.hex_count}")
    c.check(len(quads) == header.boundary_count == quality.boundary_quads, "boundary counts")
    c.check(hexes.max() < len(xyz) and quads.max() < len(xyz), "node index out of range")
    c.check(len(np.unique(hexes)) == len(xyz), "nodes used by no hex")
    vol = hex_volumes(np, xyz, hexes)
    c.check(vol.min() > 0, f"a hex of volume {vol.min()}")
    domain = 200.0 * 200.0 * 160.0
    c.check(abs(vol.sum() - domain) < 1e-9 * domain, f"total volume {vol.sum()} != {domain}")
    by_material = {m.material: m for m in quality.materials}
    c.check(sorted(by_material) == [m.id for m in header.materials], "materials of the header and report")
    for mat, st in by_material.items():
        v = vol[material == mat].sum()
        c.check(int((material == mat).sum()) == st.hexes, f"material {mat}: hex count")
        c.check(abs(v - st.volume) < 1e-9 * st.volume, f"material {mat}: volume {v} vs {st.volume}")
    c.check(abs(by_material[2].volume - 50 * 50 * 40) < 1e-6, f"iron volume {by_material[2].volume}")
    names = {t.id: t.name for t in header.boundary_tags}
    c.check(set(np.unique(tags)) <= set(names), "quad tags not in the header")
    c.check(abs(xyz[:, 0].max() - header.bbox_max.x) == 0 and xyz[:, 2].min() == header.bbox_min.z, "bbox")
    c.check(len(drm.axes) == 3 and len(drm.block_material) > 0, f"Recognize: {drm}")
    r = c.run(["recognize", c.write_json("small.json", SMALL), "--local", "-o", c.path("small.drm.json")])
    with open(c.path("small.drm.json")) as f:
        local_drm = json_format.Parse(f.read(), mesh_pb2.DividedModel())
    c.check(local_drm == drm, "Recognize differs from `hexmesh recognize --local`")
    c.check(s.stop() == 0, "server exit code")


def case_metrics_and_logs(c):
    """--metrics-listen serves Prometheus metrics; --log-json logs one JSON object a line,
    one line per call (peer, request name, hexes, seconds, status)."""
    s = c.start_server("--metrics-listen", "127.0.0.1:0", "--log-json")
    c.check(s.metrics is not None, "no 'metrics on' line")
    sp = c.write_json("small.json", SMALL)
    r = c.run(["mesh", sp, "--server", s.addr, "--stats-json", c.path("small.stats.json"), "-q"])
    c.check(r.returncode == 0, f"exit {r.returncode}")
    r = c.run(["mesh", c.write_json("bad.json", dict(SMALL, chunkBytes=1)), "--server", s.addr, "-q"])
    c.check(r.returncode == CALL + INVALID_ARGUMENT, f"exit {r.returncode}")
    with open(c.path("small.stats.json")) as f:
        hexes = json.load(f)["hexes"]
    time.sleep(0.3)  # the heartbeat refreshes the pool gauges
    text = urllib.request.urlopen(f"http://{s.metrics}/metrics", timeout=10).read().decode()
    expect = {
        'hexmesh_calls_total{code="OK",method="Generate"}': 1,
        'hexmesh_calls_total{code="INVALID_ARGUMENT",method="Generate"}': 1,
        'hexmesh_call_duration_seconds_count{method="Generate"}': 2,
        "hexmesh_calls_in_flight": 0,
        "hexmesh_hexes_total": hexes,
        "hexmesh_workers_busy": 0,
    }
    values = {}
    for line in text.splitlines():
        if line and not line.startswith("#"):
            key, _, value = line.rpartition(" ")
            values[key] = float(value)
    for key, want in expect.items():
        c.check(values.get(key) == want, f"metric {key} = {values.get(key)}, expected {want}")
    c.check(s.stop() == 0, "server exit code")
    records = []
    for line in s.log().splitlines():
        try:
            records.append(json.loads(line))
        except ValueError:
            c.check(False, f"not a JSON log line: {line}")
    calls = [x for x in records if x.get("msg") == "call"]
    c.check(len(calls) == 2, f"{len(calls)} call lines")
    for x in calls:
        for key in ("time", "level", "method", "peer", "name", "hexes", "seconds", "status"):
            c.check(key in x, f"call line without {key}: {x}")
    ok = [x for x in calls if x.get("status") == "OK"]
    c.check(len(ok) == 1 and ok[0]["hexes"] == hexes and ok[0]["name"] == "small"
            and ok[0]["peer"].startswith("ipv4:127.0.0.1:"), f"OK call line: {ok}")


def case_cli_usage(c):
    """The client's usage errors and an unreachable server."""
    sp = c.write_json("small.json", SMALL)
    r = c.run(["mesh", sp, "--local", "--server", "127.0.0.1:1"])
    c.check(r.returncode == 2, f"--local with --server: exit {r.returncode}")
    env = {k: v for k, v in os.environ.items() if k != "HEXMESH_SERVER"}
    r = c.run(["health"], env=env)
    c.check(r.returncode == 2, f"health without a server: exit {r.returncode}")
    r = c.run(["mesh", sp, "--progress", "loud", "--local"])
    c.check(r.returncode == 2, f"--progress loud: exit {r.returncode}")
    r = c.run(["mesh", sp, "--server"])
    c.check(r.returncode == 2, f"--server without a value: exit {r.returncode}")
    # nothing listens on port 1
    r = c.run(["health", "--server", "127.0.0.1:1"])
    c.check(r.returncode == CALL + UNAVAILABLE, f"health of nothing: exit {r.returncode}")
    r = c.run(["mesh", sp, "--server", "127.0.0.1:1", "-q"])
    c.check(r.returncode == CALL + UNAVAILABLE and "UNAVAILABLE" in r.stderr, f"mesh on nothing: {r.returncode}")
    # --progress json: one JSON object per line on stderr, nothing else there
    s = c.start_server()
    r = c.run(["mesh", sp, "--server", s.addr, "--progress", "json"])
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    events = []
    for line in lines:
        try:
            events.append(json.loads(line))
        except ValueError:
            c.check(False, f"not JSON on stderr: {line}")
    stages = [e["stage"] for e in events]
    c.check(r.returncode == 0 and "build" in stages and "receive" in stages and "write" not in stages,
            f"progress stages {stages}")
    c.check("mesh: small" in r.stdout, "the table goes to stdout")
    r = c.run(["mesh", sp, "--local", "--progress", "json", "-o", c.path("small.msh")])
    stages = [json.loads(line)["stage"] for line in r.stderr.splitlines() if line.strip()]
    c.check(r.returncode == 0 and "build" in stages and "write" in stages, f"local progress stages {stages}")
    c.check(s.stop() == 0, "server exit code")


CASES = {name[len("case_"):]: fn for name, fn in globals().items() if name.startswith("case_")}


def main(doc=__doc__, cases=None):
    """The command line of every e2e file: --cli, --server, --work and the case to run.
    `cases` maps names to case functions (default: this file's)."""
    cases = CASES if cases is None else cases
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cli", required=True)
    ap.add_argument("--server", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("case", choices=sorted(cases))
    args = ap.parse_args()
    run_case(args, cases[args.case])


def run_case(args, fn):
    """Runs one case in a clean work folder (args.cli, args.server, args.work), stops its
    servers, prints the tally and exits 1 when a check failed. Shared by the other e2e files."""
    threading.current_thread().name = "main"
    os.makedirs(args.work, exist_ok=True)
    for f in os.listdir(args.work):
        p = os.path.join(args.work, f)
        if os.path.isfile(p):
            os.remove(p)
    c = Case(args)
    t0 = time.time()
    try:
        fn(c)
    except Exception as e:  # noqa: BLE001 - report, clean up, fail
        import traceback
        traceback.print_exc()
        c.check(False, f"{type(e).__name__}: {e}")
    finally:
        c.cleanup()
    print(f"{c.passed} passed, {len(c.failed)} failed in {time.time() - t0:.1f} s")
    sys.exit(1 if c.failed else 0)


if __name__ == "__main__":
    main()
