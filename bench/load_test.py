#!/usr/bin/python3
"""Bounded load test of hexmesh-server on loopback (issue 5, "Load").

    bench/load_test.py --server build/server/hexmesh-server [--clients 16] [--seconds 120]
                       [--warmup 20] [--json FILE] [options]

Starts a real hexmesh-server on 127.0.0.1:0 (it prints the port it bound; also
--metrics-listen 127.0.0.1:0), generates Python stubs from proto/ now with Debian's
grpc_tools into a temporary directory, and runs N concurrent clients (threads, one gRPC
channel each) for D seconds. Each client loops: pick a request class (small: a few thousand
hexes; medium: 30-60k; large: 180-270k; over: ~3M, above the server's --max-elements),
call Generate, read the whole stream and check it, back off a little and retry the same
request when the server is busy. A fraction of the calls (--cancel-fraction) is cancelled:
half right after the first node chunk, half after a random delay.

Checked, each a failure (exit 1) when it does not hold:
  * every stream: progress* -> one header -> node chunks -> hex chunks -> boundary chunks ->
    one quality report, each kind contiguous from first_index 0 and covering the header's
    count, every chunk <= chunkBytes, hexes/nodes/boundary quads of the quality report equal
    to the header's and to the counts the same model gave in the calibration call;
  * statuses: OK; CANCELLED only for a call this client cancelled; RESOURCE_EXHAUSTED "server
    busy" before any response (counted apart, retried after a back-off) or, for the "over"
    class only, RESOURCE_EXHAUSTED for the element budget. Anything else fails;
  * the server is alive during and after the load, health SERVING at the end, its gauges
    (calls in flight, workers busy, jobs queued) back to 0, its hexmesh_calls_total by code
    and hexmesh_hexes_total consistent with the clients' counts (allowing only for the races
    of client-side cancellation), no warn/error line in its log, and it exits 0 on SIGTERM;
  * resident memory flat once warm: the highest VmRSS (sampled every 0.5 s from
    /proc/PID/status) in the last --window seconds of the load is at most the highest in the
    --window seconds after --warmup plus max(--rss-growth-mb, --rss-growth-pct %); and the
    idle RSS after the load is at most the idle RSS after the calibration plus the same bound.

Prints a summary (throughput in calls/s and hexes/s of completed calls, p50/p99 latency per
class and overall, counts per status, peak RSS, RSS flatness, machine and its load) and
writes it as JSON with --json. Exit status: 0 all checks held, 1 a check failed, 2 setup.
"""
import argparse
import collections
import json
import os
import platform
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, ".."))
PROTO = os.path.join(REPO, "proto")
sys.path.insert(0, os.path.join(REPO, "tests", "tools"))
from server_banner import read_banner  # noqa: E402  (shared with tests/server)
DEFAULT_CHUNK = 1 << 20   # MeshRequest.chunk_bytes 0 = 1 MiB


# -- models -----------------------------------------------------------------------------

def pt(x, y, z):
    return {"x": x, "y": y, "z": z}


def box_model(name, base, size, radius, chunk_bytes=0):
    """An air box 200 x 200 x 160 with an iron box and one refinement bubble around it."""
    m = {
        "name": name,
        "domain": {"box": {"min": pt(0, 0, 0), "max": pt(200, 200, 160)}, "material": 1, "name": "air"},
        "bodies": [{"name": "iron", "material": 2, "box": {"min": pt(40, 50, 50), "max": pt(90, 100, 90)}}],
        "density": {"baseSize": base,
                    "bubbles": [{"center": pt(65, 75, 70), "radius": radius, "size": size}]},
    }
    if chunk_bytes:
        m["chunkBytes"] = chunk_bytes
    return m


# Hex counts of hexmesh 0.1.0 (the calibration call re-measures them on every run).
MODELS = {
    "small": [box_model("small-a", 40, 14, 30),                      # ~3.2k hexes
              box_model("small-b", 30, 10, 25, chunk_bytes=65536),   # ~4.6k
              box_model("small-c", 20, 6, 10)],                      # ~8.7k
    "medium": [box_model("medium-a", 20, 6, 30),                     # ~38k
               box_model("medium-b", 20, 3, 30, chunk_bytes=262144),  # ~54k
               box_model("medium-c", 10, 3.4, 50)],                  # ~62k
    "large": [box_model("large-a", 10, 1.2, 25),                     # ~178k
              box_model("large-b", 10, 1.2, 30, chunk_bytes=262144),  # ~261k
              box_model("large-c", 20, 3, 55)],                      # ~265k
    "over": [box_model("over-a", 20, 2, 45)],                        # ~3.1M > --max-elements
}
CLASSES = ("small", "medium", "large", "over")


# -- helpers ----------------------------------------------------------------------------

def percentile(values, p):
    """Linear interpolation between closest ranks (numpy's default)."""
    if not values:
        return None
    v = sorted(values)
    k = (len(v) - 1) * p / 100.0
    lo = int(k)
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def proc_status_kb(pid, key):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def proc_cpu_seconds(pid):
    """utime + stime of a process (its threads included)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def machine_busy_seconds():
    """CPU seconds the whole machine spent not idle (all cores), from /proc/stat."""
    with open("/proc/stat") as f:
        parts = f.readline().split()[1:]
    vals = [int(x) for x in parts[:8]]
    idle = vals[3] + vals[4]  # idle + iowait
    return (sum(vals) - idle) / os.sysconf("SC_CLK_TCK")


def machine_info():
    info = {"hostname": platform.node(), "kernel": platform.release(), "cpus": os.cpu_count()}
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
        with open("/proc/meminfo") as f:
            info["mem_gib"] = round(int(f.readline().split()[1]) / 2**20, 1)
        with open("/proc/cpuinfo") as f:
            if re.search(r"^flags\s*:.*\bhypervisor\b", f.read(), re.M):
                info["hypervisor"] = True  # a virtual machine
        with open("/etc/debian_version") as f:
            info["debian"] = f.read().strip()
    except OSError:
        pass
    try:
        virt = subprocess.run(["systemd-detect-virt"], capture_output=True, text=True, timeout=5).stdout.strip()
        if virt:
            info["virt"] = virt
    except (OSError, subprocess.SubprocessError):
        pass
    return info


def git_commit(path):
    try:
        r = subprocess.run(["git", "-C", path, "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                           timeout=10)
        if r.returncode == 0:
            return r.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    return None


def proto_stubs(work):
    """Python stubs for hexmesh/v1 generated now, with Debian's grpc_tools, into work/stubs."""
    out = os.path.join(work, "stubs")
    os.makedirs(out, exist_ok=True)
    cmd = [sys.executable, "-m", "grpc_tools.protoc", f"-I{PROTO}", f"--python_out={out}",
           f"--grpc_python_out={out}", "hexmesh/v1/mesh.proto", "hexmesh/v1/mesh_service.proto"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise SetupError(f"grpc_tools.protoc failed: {r.stderr}")
    sys.path.insert(0, out)
    from hexmesh.v1 import mesh_pb2, mesh_service_pb2_grpc  # noqa: E402
    return mesh_pb2, mesh_service_pb2_grpc


class SetupError(Exception):
    pass


class StreamError(Exception):
    """A Generate stream that broke the protocol (order, counts, sizes)."""


# -- the server -------------------------------------------------------------------------

class Server:
    def __init__(self, binary, args, work):
        self.log_path = os.path.join(work, "server.log")
        self.log_file = open(self.log_path, "w")
        self.cmd = [binary, "--listen", "127.0.0.1:0", "--metrics-listen", "127.0.0.1:0", *args]
        print(f"$ {' '.join(self.cmd)}", flush=True)
        self.proc = subprocess.Popen(self.cmd, stdout=subprocess.PIPE, stderr=self.log_file, text=True,
                                     stdin=subprocess.DEVNULL)
        banner = read_banner(self.proc, timeout=20)
        self.addr, self.metrics = banner["listening"], banner["metrics"]
        if self.addr is None:
            self.proc.kill()
            self.proc.wait()
            raise SetupError(f"hexmesh-server did not start (exit {self.proc.returncode}): {self.log()[-2000:]}")
        print(f"  server at {self.addr}, metrics at {self.metrics}, pid {self.proc.pid}", flush=True)

    def alive(self):
        return self.proc.poll() is None

    def log(self):
        if not self.log_file.closed:
            self.log_file.flush()
        with open(self.log_path, errors="replace") as f:
            return f.read()

    def rss_kb(self):
        return proc_status_kb(self.proc.pid, "VmRSS")

    def hwm_kb(self):
        return proc_status_kb(self.proc.pid, "VmHWM")

    def scrape(self):
        """The Prometheus text as {(name, frozenset(labels)): value}."""
        text = urllib.request.urlopen(f"http://{self.metrics}/metrics", timeout=10).read().decode()
        out = {}
        for line in text.splitlines():
            if not line or line.startswith("#"):
                continue
            m = re.match(r"([a-zA-Z_:][a-zA-Z0-9_:]*)(\{([^}]*)\})?\s+(\S+)", line)
            if not m:
                continue
            labels = frozenset(re.findall(r'(\w+)="([^"]*)"', m.group(3) or ""))
            out[(m.group(1), labels)] = float(m.group(4))
        return out

    def stop(self, timeout=40):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            rc = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            rc = "killed after timeout"
        self.log_file.close()
        return rc


# -- one call ---------------------------------------------------------------------------

class Outcome:
    __slots__ = ("cls", "model", "status", "details", "seconds", "hexes", "bytes", "messages", "cancel",
                 "cancelled", "cancel_late", "got_header", "error", "t_start", "t_first", "counts")

    def __init__(self, cls, model, cancel):
        self.cls, self.model, self.cancel = cls, model, cancel
        self.status = self.details = self.error = None
        self.seconds = 0.0
        self.hexes = self.bytes = self.messages = 0
        self.cancelled = self.cancel_late = self.got_header = False
        self.t_start = self.t_first = self.counts = None


def check_stream(call, request, expected, out, cancel_mode, chunk_limit):
    """Reads the Generate stream `call`, checking order, contiguity and sizes. Cancels it after
    the first node chunk when cancel_mode == "first_chunk". Returns the quality report."""
    header = quality = None
    phase = 0  # 0 progress, 1 header, 2 nodes, 3 hexes, 4 boundary, 5 quality
    seen = {2: 0, 3: 0, 4: 0}
    want = {}
    order = {"progress": 0, "header": 1, "nodes": 2, "hexes": 3, "boundary": 4, "quality": 5}
    for ev in call:
        out.messages += 1
        kind = ev.WhichOneof("event")
        if out.t_first is None:
            out.t_first = time.monotonic()
        if kind is None:
            raise StreamError("a response with no event set")
        if phase == 5:
            raise StreamError(f"a {kind} message after the quality report")
        p = order[kind]
        if p < phase or (p == phase and p in (1, 5)) or (p == 0 and phase > 0):
            raise StreamError(f"{kind} after {[k for k, v in order.items() if v == phase][0]}")
        if p >= 2 and header is None:
            raise StreamError(f"{kind} before the header")
        # leaving a chunk phase: it must be complete
        for q in (2, 3, 4):
            if phase <= q < p and header is not None and seen[q] != want[q]:
                raise StreamError(f"{['nodes', 'hexes', 'boundary'][q - 2]}: {seen[q]} of {want[q]} sent "
                                  f"before {kind}")
        phase = p
        if kind == "header":
            header = ev.header
            out.got_header = True
            out.counts = (header.node_count, header.hex_count, header.boundary_count)
            want = {2: header.node_count, 3: header.hex_count, 4: header.boundary_count}
            if expected and (header.node_count, header.hex_count, header.boundary_count) != expected:
                raise StreamError(f"header counts {header.node_count}/{header.hex_count}/{header.boundary_count}"
                                  f" != calibration {expected[0]}/{expected[1]}/{expected[2]} (nodes/hexes/quads)")
            continue
        if kind == "progress":
            continue
        if kind == "quality":
            quality = ev.quality
            continue
        size = ev.ByteSize()
        out.bytes += size
        if size > chunk_limit:
            raise StreamError(f"a {kind} chunk of {size} bytes > chunkBytes {chunk_limit}")
        c = getattr(ev, kind)
        if kind == "nodes":
            n, ok = len(c.xyz) // 3, len(c.xyz) % 3 == 0
        elif kind == "hexes":
            n, ok = len(c.material), len(c.nodes) == 8 * len(c.material)
        else:
            n, ok = len(c.tag), len(c.nodes) == 4 * len(c.tag)
        if not ok or n == 0:
            raise StreamError(f"a malformed or empty {kind} chunk at {c.first_index}")
        if c.first_index != seen[p]:
            raise StreamError(f"{kind} chunk at first_index {c.first_index}, expected {seen[p]}")
        seen[p] += n
        if seen[p] > want[p]:
            raise StreamError(f"{kind}: {seen[p]} items sent, header says {want[p]}")
        if kind == "nodes" and cancel_mode == "first_chunk" and not out.cancelled and not out.cancel_late:
            if call.cancel():
                out.cancelled = True
            else:
                out.cancel_late = True
    if header is None or quality is None:
        raise StreamError(f"stream ended OK without {'a header' if header is None else 'a quality report'}")
    for q in (2, 3, 4):
        if seen[q] != want[q]:
            raise StreamError(f"{['nodes', 'hexes', 'boundary'][q - 2]}: {seen[q]} of {want[q]} sent")
    if (quality.nodes, quality.hexes, quality.boundary_quads) != (header.node_count, header.hex_count,
                                                                   header.boundary_count):
        raise StreamError(f"quality counts {quality.nodes}/{quality.hexes}/{quality.boundary_quads} != header "
                          f"{header.node_count}/{header.hex_count}/{header.boundary_count}")
    if quality.name != request.name:
        raise StreamError(f"quality name {quality.name!r} != request name {request.name!r}")
    return quality


def one_call(grpc, stub, request, cls, model, expected, cancel_mode, delay, timeout):
    out = Outcome(cls, model, cancel_mode)
    chunk_limit = request.chunk_bytes or DEFAULT_CHUNK
    out.t_start = time.monotonic()
    call = stub.Generate(request, timeout=timeout)
    timer = None
    if cancel_mode == "delay":
        def fire():
            if call.cancel():
                out.cancelled = True
            else:
                out.cancel_late = True
        timer = threading.Timer(delay, fire)
        timer.daemon = True
        timer.start()
    try:
        q = check_stream(call, request, expected, out, cancel_mode, chunk_limit)
        out.status = "OK"
        out.hexes = q.hexes
    except grpc.RpcError as e:
        out.status = e.code().name if e.code() else "UNKNOWN"
        out.details = e.details()
    except StreamError as e:
        out.status = "STREAM_ERROR"
        out.error = str(e)
        call.cancel()
    finally:
        if timer is not None:
            timer.cancel()
            timer.join()
    out.seconds = time.monotonic() - out.t_start
    return out


def classify(o):
    """(kind, failure message or None). kind is one of ok, cancelled, busy, budget, failure."""
    if o.status == "OK":
        if o.cls == "over":
            return "failure", f"{o.model}: OK for a request over --max-elements"
        if o.cancelled:  # cancel() said the call was still running, yet the stream completed
            return "failure", f"{o.model}: completed OK after this client cancelled it"
        return "ok", None
    if o.status == "CANCELLED":
        if o.cancelled:
            return "cancelled", None
        return "failure", f"{o.model}: CANCELLED that this client did not cancel ({o.details})"
    if o.status == "RESOURCE_EXHAUSTED":
        details = o.details or ""
        if details.startswith("server busy"):
            if o.got_header:
                return "failure", f"{o.model}: 'server busy' after the header: {details}"
            return "busy", None
        if o.cls == "over" and not o.got_header:
            return "budget", None
        return "failure", f"{o.model}: RESOURCE_EXHAUSTED: {details}"
    if o.status == "STREAM_ERROR":
        return "failure", f"{o.model}: broken stream: {o.error}"
    return "failure", f"{o.model}: {o.status}: {o.details}"


# -- the run ----------------------------------------------------------------------------

def run(args):
    failures = []
    failure_lock = threading.Lock()

    def fail(msg, first=False):
        with failure_lock:
            if first:
                failures.insert(0, msg)
                print(f"FAIL: {msg}", flush=True)
                return
            failures.append(msg)
            if len(failures) <= 30:
                print(f"FAIL: {msg}", flush=True)

    work = args.work or tempfile.mkdtemp(prefix="hexmesh-load.")
    os.makedirs(work, exist_ok=True)
    try:
        import grpc
        from google.protobuf import json_format
    except ImportError as e:
        raise SetupError(f"{e}: install Debian's python3-grpcio and python3-grpc-tools")
    mesh_pb2, grpc_stubs = proto_stubs(work)

    server_args = ["--max-concurrent", str(args.max_concurrent), "--max-queued", str(args.max_queued),
                   "--max-elements", str(args.max_elements), *args.server_arg]
    info = {"started_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()), "machine": machine_info(),
            "commit": args.commit or git_commit(REPO), "server_binary": os.path.abspath(args.server),
            "loadavg_start": open("/proc/loadavg").read().split()[:3]}
    server = Server(args.server, server_args, work)
    info["server_command"] = " ".join(server.cmd)
    # each client its own connection (by default gRPC Python shares one among equal channels)
    channel_opts = [("grpc.max_receive_message_length", -1), ("grpc.use_local_subchannel_pool", 1)]
    requests = {}
    for cls in CLASSES:
        for m in MODELS[cls]:
            requests[m["name"]] = (cls, json_format.Parse(json.dumps(m), mesh_pb2.MeshRequest()))
    rng = random.Random(args.seed)
    weights = {"small": args.mix[0], "medium": args.mix[1], "large": args.mix[2], "over": args.over_fraction}

    samples = []  # (t, rss_kb)
    stop_sampling = threading.Event()
    server_died = threading.Event()

    def sampler():
        while not stop_sampling.is_set():
            rss = server.rss_kb()
            if rss is None or not server.alive():
                server_died.set()
                server.proc.poll()
                info["server_died_after_s"] = round(time.monotonic() - t0, 1)
                fail(f"hexmesh-server died {info['server_died_after_s']:g} s into the load (exit status "
                     f"{server.proc.returncode}; negative = killed by that signal); log tail: "
                     f"{server.log()[-1500:]}", first=True)
                return
            samples.append((time.monotonic(), rss))
            stop_sampling.wait(args.sample_interval)

    # Calibration: each model twice, alone; the first call's counts are what every later call
    # of that model must give (the second call checks that they are reproducible).
    print("== calibration: each model twice, alone", flush=True)
    expected = {}
    calib = {}
    with grpc.insecure_channel(server.addr, options=channel_opts) as ch:
        stub = grpc_stubs.MeshServiceStub(ch)
        for name, (cls, req) in requests.items():
            for attempt in range(1 if cls == "over" else 2):
                o = one_call(grpc, stub, req, cls, name, expected.get(name), None, 0, args.call_timeout)
                kind, msg = classify(o)
                if cls == "over" and kind != "budget":
                    fail(f"calibration {name}: expected RESOURCE_EXHAUSTED for the element budget, got "
                         f"{o.status} {o.details or o.error or ''}")
                elif cls != "over" and kind != "ok":
                    fail(f"calibration {name}: {msg}")
                if kind == "ok" and attempt == 0:
                    expected[name] = o.counts
                calib.setdefault(name, []).append({"status": o.status, "hexes": o.hexes, "nodes": o.counts[0] if
                                                   o.counts else None, "seconds": round(o.seconds, 3),
                                                   "mb": round(o.bytes / 1e6, 2), "messages": o.messages,
                                                   "details": o.details})
                print(f"  {name:9s} {cls:6s} {o.status:18s} {o.hexes:9,d} hexes {o.seconds:7.3f} s "
                      f"{o.bytes / 1e6:6.1f} MB in {o.messages} messages"
                      + (f": {o.details}" if o.details else ""), flush=True)
    alone = {name: min(c["seconds"] for c in v) for name, v in calib.items()}
    if failures:
        server.stop()
        return finish(args, info, failures, {}, work)
    time.sleep(1.0)
    idle_before = server.rss_kb()
    print(f"  server idle after calibration: {idle_before / 1024:.1f} MiB RSS", flush=True)

    # The load.
    print(f"== load: {args.clients} clients for {args.seconds:g} s (warm-up {args.warmup:g} s), "
          f"mix small/medium/large {args.mix[0]:g}/{args.mix[1]:g}/{args.mix[2]:g}, over-budget "
          f"{args.over_fraction:g}, cancelled {args.cancel_fraction:g}", flush=True)
    outcomes = []
    outcome_lock = threading.Lock()
    e2e = collections.defaultdict(list)  # class -> seconds from the first attempt to OK (with retries)
    retries = collections.defaultdict(list)  # class -> busy answers before the OK
    cpu0 = (machine_busy_seconds(), proc_cpu_seconds(server.proc.pid), sum(os.times()[:2]))
    t0 = time.monotonic()
    t_end = t0 + args.seconds
    threading.Thread(target=sampler, daemon=True).start()

    def client(idx):
        r = random.Random(rng.random() + idx)
        classes = list(weights)
        with grpc.insecure_channel(server.addr, options=channel_opts) as ch:
            stub = grpc_stubs.MeshServiceStub(ch)
            while time.monotonic() < t_end and not server_died.is_set():
                cls = r.choices(classes, weights=[weights[c] for c in classes])[0]
                m = r.choice(MODELS[cls])
                name = m["name"]
                req = requests[name][1]
                cancel_mode, delay = None, 0.0
                if cls != "over" and r.random() < args.cancel_fraction:
                    cancel_mode = "first_chunk" if r.random() < 0.5 else "delay"
                    # within the call's likely life: its time alone x 5 + 50 ms, at most --cancel-max-delay
                    delay = r.uniform(0.0, min(args.cancel_max_delay, 5 * alone[name] + 0.05))
                first = time.monotonic()
                busy = 0
                while True:
                    o = one_call(grpc, stub, req, cls, name, expected.get(name), cancel_mode, delay,
                                 args.call_timeout)
                    kind, msg = classify(o)
                    with outcome_lock:
                        outcomes.append((o, kind, o.t_start - t0))
                    if msg:
                        fail(msg)
                    if kind == "failure":  # e.g. UNAVAILABLE: do not spin
                        time.sleep(r.uniform(args.backoff_min, args.backoff_max))
                    if kind != "busy":
                        break
                    busy += 1
                    if time.monotonic() >= t_end or server_died.is_set():
                        break
                    time.sleep(r.uniform(args.backoff_min, args.backoff_max))
                if kind == "ok":
                    with outcome_lock:
                        e2e[cls].append(time.monotonic() - first)
                        retries[cls].append(busy)

    threads = [threading.Thread(target=client, args=(i,), name=f"client{i}", daemon=True)
               for i in range(args.clients)]
    for th in threads:
        th.start()
    for th in threads:
        th.join(max(1.0, t_end + args.call_timeout + 30 - time.monotonic()))
    stuck = [th.name for th in threads if th.is_alive()]
    if stuck:
        fail(f"clients still in a call {args.call_timeout + 30:g} s after the end: {', '.join(stuck)}")
    t_done = time.monotonic()
    cpu1 = (machine_busy_seconds(), proc_cpu_seconds(server.proc.pid), sum(os.times()[:2]))
    time.sleep(0.3)
    stop_sampling.set()
    load_wall = t_done - t0
    print(f"  load done in {load_wall:.1f} s", flush=True)

    # After the load: gauges back to 0, health, idle memory, metrics vs client counts, SIGTERM.
    after = {}
    if server.alive():
        settled = False
        m, g = {}, {}
        for _ in range(50):
            try:
                m = server.scrape()
            except OSError as e:
                fail(f"metrics at {server.metrics}: {e}")
                break
            g = {k: m.get((k, frozenset()), -1) for k in ("hexmesh_calls_in_flight", "hexmesh_workers_busy",
                                                         "hexmesh_jobs_queued")}
            if all(v == 0 for v in g.values()):
                settled = True
                break
            time.sleep(0.2)
        after["gauges"] = g
        if not settled:
            fail(f"server gauges not back to 0 after the load: {g}")
        time.sleep(1.0)
        after["idle_rss_kb"] = server.rss_kb()
        try:
            with grpc.insecure_channel(server.addr) as ch:
                health = ch.unary_unary("/grpc.health.v1.Health/Check")(b"", timeout=10)
            after["health"] = "SERVING" if health == b"\x08\x01" else repr(health)
        except grpc.RpcError as e:
            after["health"] = f"{e.code().name}: {e.details()}"
        if after["health"] != "SERVING":
            fail(f"health after the load: {after['health']}")
        server_calls = collections.Counter()
        for (name, labels), v in m.items():
            if name == "hexmesh_calls_total" and dict(labels).get("method") == "Generate":
                server_calls[dict(labels).get("code")] += int(v)
        after["server_generate_calls"] = dict(server_calls)
        after["server_hexes_total"] = m.get(("hexmesh_hexes_total", frozenset()))
        after["peak_rss_kb"] = server.hwm_kb()
    else:
        fail("hexmesh-server is not running after the load")
    rc = server.stop()
    after["exit"] = rc
    if rc != 0:
        fail(f"hexmesh-server exit status {rc} after SIGTERM, expected 0")
    log = server.log()
    levels = collections.Counter()
    bad_log = []
    for line in log.splitlines():
        lv = re.match(r"\S+ \S+ (\w+) ", line) or re.search(r'"level":"(\w+)"', line)
        level = lv.group(1) if lv else "other"
        levels[level] += 1
        if level in ("warn", "warning", "error", "critical", "other") or \
                re.search(r"Sanitizer|terminate called|Segmentation", line):
            bad_log.append(line)
    after["log_lines_by_level"] = dict(levels)
    after["log_bad_lines"] = bad_log[:20]
    peers = {m.group(1) for m in re.finditer(r"peer=(\S+)", log)}
    after["distinct_peers"] = len(peers)
    if bad_log:
        fail(f"{len(bad_log)} warning, error or unexpected lines in the server log, first: {bad_log[0]}")

    cpu = {"machine_busy_s": cpu1[0] - cpu0[0],
           "server_cpu_s": cpu1[1] - cpu0[1] if cpu1[1] is not None and cpu0[1] is not None else 0,
           "load_test_cpu_s": cpu1[2] - cpu0[2]}
    cpu["others_cpu_s"] = cpu["machine_busy_s"] - cpu["server_cpu_s"] - cpu["load_test_cpu_s"]
    info["loadavg_end"] = open("/proc/loadavg").read().split()[:3]
    results = summarize(args, outcomes, e2e, retries, samples, t0, t_done, load_wall, idle_before, after, cpu, calib,
                        expected, fail)
    return finish(args, info, failures, results, work)


def summarize(args, outcomes, e2e, retries, samples, t0, t_done, load_wall, idle_before, after, cpu, calib, expected,
              fail):
    counts = collections.Counter(kind for _, kind, _ in outcomes)
    status_counts = collections.Counter(o.status for o, _, _ in outcomes)
    per_class = {}
    for cls in CLASSES:
        mine = [o for o, kind, _ in outcomes if o.cls == cls]
        ok = [o for o, kind, _ in outcomes if o.cls == cls and kind == "ok"]
        lat = [o.seconds for o in ok]
        per_class[cls] = {
            "attempts": len(mine),
            "ok": len(ok),
            "cancelled": sum(1 for o, kind, _ in outcomes if o.cls == cls and kind == "cancelled"),
            "cancel_too_late_ok": sum(1 for o in ok if o.cancel_late),
            "busy": sum(1 for o, kind, _ in outcomes if o.cls == cls and kind == "busy"),
            "budget": sum(1 for o, kind, _ in outcomes if o.cls == cls and kind == "budget"),
            "failures": sum(1 for o, kind, _ in outcomes if o.cls == cls and kind == "failure"),
            "hexes_per_call": sorted({o.hexes for o in ok}),
            "p50_s": percentile(lat, 50), "p99_s": percentile(lat, 99), "max_s": max(lat) if lat else None,
            "e2e_p50_s": percentile(e2e[cls], 50), "e2e_p99_s": percentile(e2e[cls], 99),
            "e2e_max_s": max(e2e[cls]) if e2e[cls] else None,
            "retries_max": max(retries[cls]) if retries[cls] else 0,
        }
    ok_all = [o for o, kind, _ in outcomes if kind == "ok"]
    lat_all = [o.seconds for o in ok_all]
    e2e_all = [s for v in e2e.values() for s in v]
    busy_lat = [o.seconds for o, kind, _ in outcomes if kind == "busy"]
    budget_lat = [o.seconds for o, kind, _ in outcomes if kind == "budget"]
    hexes = sum(o.hexes for o in ok_all)
    mbytes = sum(o.bytes for o in ok_all) / 1e6
    cancels = [o for o, kind, _ in outcomes if o.cancel]
    cancel_modes = collections.Counter((o.cancel, "cancelled" if o.cancelled else "completed first")
                                       for o in cancels if o.status in ("OK", "CANCELLED"))

    # memory
    rel = [(t - t0, kb) for t, kb in samples]
    load_s = min(args.seconds, t_done - t0)
    window = args.window if args.window else max(5.0, min(20.0, (load_s - args.warmup) / 4))
    warm = [kb for t, kb in rel if args.warmup <= t < args.warmup + window]
    late = [kb for t, kb in rel if load_s - window <= t <= load_s]
    post = [(t, kb) for t, kb in rel if args.warmup <= t <= load_s]
    mem = {"samples": len(samples), "interval_s": args.sample_interval, "window_s": window,
           "idle_after_calibration_kb": idle_before, "idle_after_load_kb": after.get("idle_rss_kb"),
           "peak_rss_kb_vmhwm": after.get("peak_rss_kb"),
           "max_sampled_rss_kb": max((kb for _, kb in rel), default=None)}
    at = lambda s: min(rel, key=lambda x: abs(x[0] - s))[1] if rel else None  # noqa: E731
    mem["rss_at_warmup_end_kb"] = at(args.warmup)
    mem["rss_at_end_kb"] = at(load_s)
    bound_kb = lambda base: max(args.rss_growth_mb * 1024, base * args.rss_growth_pct / 100.0)  # noqa: E731
    if warm and late:
        mem["warm_window_max_kb"] = max(warm)
        mem["end_window_max_kb"] = max(late)
        mem["warm_window_median_kb"] = percentile(warm, 50)
        mem["end_window_median_kb"] = percentile(late, 50)
        growth = max(late) - max(warm)
        mem["growth_kb"] = growth
        mem["bound_kb"] = bound_kb(max(warm))
        if growth > mem["bound_kb"]:
            fail(f"RSS not flat: the highest RSS of the last {window:g} s is {max(late) / 1024:.1f} MiB, "
                 f"{growth / 1024:.1f} MiB above the {max(warm) / 1024:.1f} MiB after warm-up "
                 f"(bound {mem['bound_kb'] / 1024:.1f} MiB)")
    else:
        fail(f"too few RSS samples for the flatness check (warm {len(warm)}, end {len(late)}): "
             f"--seconds must exceed --warmup + 2 x window")
    if len(post) >= 3:  # least-squares slope after warm-up, MiB per minute
        n = len(post)
        mt = sum(t for t, _ in post) / n
        mk = sum(kb for _, kb in post) / n
        den = sum((t - mt) ** 2 for t, _ in post)
        mem["slope_mib_per_min"] = (sum((t - mt) * (kb - mk) for t, kb in post) / den) * 60 / 1024 if den else 0
    if idle_before and after.get("idle_rss_kb"):
        idle_growth = after["idle_rss_kb"] - idle_before
        mem["idle_growth_kb"] = idle_growth
        if idle_growth > bound_kb(idle_before):
            fail(f"idle RSS after the load {after['idle_rss_kb'] / 1024:.1f} MiB is {idle_growth / 1024:.1f} MiB "
                 f"above the idle RSS after calibration ({idle_before / 1024:.1f} MiB)")

    # the server's own counts
    sc = after.get("server_generate_calls", {})
    if sc:
        calib_ok = sum(1 for v in calib.values() for c in v if c["status"] == "OK")
        calib_re = sum(1 for v in calib.values() for c in v if c["status"] == "RESOURCE_EXHAUSTED")
        client_total = len(outcomes) + calib_ok + calib_re
        server_total = sum(sc.values())
        odd = {k: v for k, v in sc.items() if k not in ("OK", "CANCELLED", "RESOURCE_EXHAUSTED")}
        if odd:
            fail(f"the server counted other statuses: {odd}")
        # A call this client cancelled may end on the server as CANCELLED, or as OK (it had
        # finished), or RESOURCE_EXHAUSTED (the cancel overtook the server's busy answer), or not
        # at all (cancelled before it reached the server). Everything else must match exactly.
        c_cancel = counts["cancelled"]
        s_ok, s_re, s_can = sc.get("OK", 0), sc.get("RESOURCE_EXHAUSTED", 0), sc.get("CANCELLED", 0)
        c_ok, c_re = counts["ok"] + calib_ok, counts["busy"] + counts["budget"] + calib_re
        acct = {"server": dict(sc), "clients": {"OK": c_ok, "RESOURCE_EXHAUSTED": c_re, "CANCELLED": c_cancel},
                "cancelled_ended_ok_on_server": s_ok - c_ok, "cancelled_ended_busy_on_server": s_re - c_re,
                "cancelled_never_reached_server": client_total - server_total}
        after["accounting"] = acct
        if not (s_ok >= c_ok and s_re >= c_re and s_can <= c_cancel and server_total <= client_total and
                (s_ok - c_ok) + (s_re - c_re) + (client_total - server_total) == c_cancel - s_can):
            fail(f"the server's Generate counts {dict(sc)} (total {server_total}) do not match the clients' "
                 f"(OK {c_ok}, RESOURCE_EXHAUSTED {c_re}, CANCELLED {c_cancel}, total {client_total}) even "
                 f"allowing for the calls the clients cancelled")
        # hexmesh_hexes_total counts the hexes of OK calls: the clients' OK hexes, plus those of
        # the calls that ended OK on the server although the client had cancelled them
        s_hexes = after.get("server_hexes_total") or 0
        c_hexes = sum(o.hexes for o, kind, _ in outcomes if kind == "ok") + \
            sum(c["hexes"] for v in calib.values() for c in v if c["status"] == "OK")
        biggest = max((n[1] for n in expected.values() if n), default=0)
        acct["hexes"] = {"server": s_hexes, "clients": c_hexes}
        if not (c_hexes <= s_hexes <= c_hexes + max(0, s_ok - c_ok) * biggest):
            fail(f"the server's hexmesh_hexes_total {s_hexes:.0f} does not match the clients' {c_hexes} hexes of "
                 f"OK calls (+ at most {max(0, s_ok - c_ok)} calls that ended OK after a client cancel)")

    return {
        "load_wall_s": load_wall,
        "counts": dict(counts), "statuses": dict(status_counts),
        "throughput_calls_per_s": len(ok_all) / load_wall if load_wall else 0,
        "throughput_hexes_per_s": hexes / load_wall if load_wall else 0,
        "throughput_mb_per_s": mbytes / load_wall if load_wall else 0,
        "hexes_completed": hexes,
        "latency_ok": {"p50_s": percentile(lat_all, 50), "p99_s": percentile(lat_all, 99),
                       "max_s": max(lat_all) if lat_all else None},
        "latency_e2e_with_retries": {"p50_s": percentile(e2e_all, 50), "p99_s": percentile(e2e_all, 99),
                                     "max_s": max(e2e_all) if e2e_all else None},
        "busy_reply_s": {"p50_s": percentile(busy_lat, 50), "p99_s": percentile(busy_lat, 99),
                         "max_s": max(busy_lat) if busy_lat else None},
        "budget_reply_s": {"p50_s": percentile(budget_lat, 50), "max_s": max(budget_lat) if budget_lat else None},
        "per_class": per_class,
        "cancels": {f"{a} -> {b}": v for (a, b), v in sorted(cancel_modes.items())},
        "memory": mem, "after": after, "cpu": cpu, "calibration": calib,
        "rss_trace": [(round(t, 1), kb) for t, kb in rel[::max(1, len(rel) // 400)]],
    }


def fmt_s(v):
    return "-" if v is None else f"{v:.3f}"


def mib(kb):
    return "-" if kb is None else f"{kb / 1024:.1f}"


def finish(args, info, failures, results, work_dir):
    r = results or {}
    print("\n== summary")
    m = info["machine"]
    print(f"machine   {m.get('cpu', '?')}, {m.get('cpus')} CPUs, {m.get('mem_gib', '?')} GiB, "
          f"{m.get('virt', 'no container')}{', in a VM' if m.get('hypervisor') else ''}, "
          f"Debian {m.get('debian', '?')}, kernel {m.get('kernel')}")
    print(f"commit    {info.get('commit')}; server: {info.get('server_command', '')}")
    print(f"started   {info['started_utc']} UTC; load average {' '.join(info['loadavg_start'])} at start, "
          f"{' '.join(info.get('loadavg_end', ['?']))} at end")
    if r:
        cpu = r["cpu"]
        print(f"load      {args.clients} clients starting calls for {args.seconds:g} s, all done after "
              f"{r['load_wall_s']:.1f} s; warm-up {args.warmup:g} s")
        print(f"CPU       server {cpu['server_cpu_s']:.1f} s, load test {cpu['load_test_cpu_s']:.1f} s, "
              f"rest of the machine {cpu['others_cpu_s']:.1f} s, of {r['load_wall_s'] * (m.get('cpus') or 1):.0f} "
              f"core-seconds")
        print(f"throughput {r['throughput_calls_per_s']:.2f} calls/s, {r['throughput_hexes_per_s']:,.0f} hexes/s, "
              f"{r['throughput_mb_per_s']:.1f} MB/s of chunks (completed calls; "
              f"{r['hexes_completed']:,d} hexes in {r['counts'].get('ok', 0)} calls)")
        print("statuses  " + ", ".join(f"{k} {v}" for k, v in sorted(r["statuses"].items())))
        print("outcomes  " + ", ".join(f"{k} {v}" for k, v in sorted(r["counts"].items())))
        if r["cancels"]:
            print("cancels   " + ", ".join(f"{k}: {v}" for k, v in r["cancels"].items()))
        print()
        print("| class | hexes per call | attempts | OK | cancelled | busy (RE) | budget (RE) | failures | "
              "p50 s | p99 s | max s | p50 s with retries | p99 s with retries |")
        print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for cls, c in r["per_class"].items():
            hx = c["hexes_per_call"]
            hx = f"{hx[0]:,}-{hx[-1]:,}" if len(hx) > 1 else (f"{hx[0]:,}" if hx else
                                                              "(refused; ~3.1M)" if cls == "over" else "-")
            print(f"| {cls} | {hx} | {c['attempts']} | {c['ok']} | {c['cancelled']} | {c['busy']} | {c['budget']} | "
                  f"{c['failures']} | {fmt_s(c['p50_s'])} | {fmt_s(c['p99_s'])} | {fmt_s(c['max_s'])} | "
                  f"{fmt_s(c['e2e_p50_s'])} | {fmt_s(c['e2e_p99_s'])} |")
        lo, le = r["latency_ok"], r["latency_e2e_with_retries"]
        tot = collections.Counter()
        for c in r["per_class"].values():
            for k in ("attempts", "ok", "cancelled", "busy", "budget", "failures"):
                tot[k] += c[k]
        print(f"| all | | {tot['attempts']} | {tot['ok']} | {tot['cancelled']} | {tot['busy']} | {tot['budget']} | "
              f"{tot['failures']} | {fmt_s(lo['p50_s'])} | {fmt_s(lo['p99_s'])} | {fmt_s(lo['max_s'])} | "
              f"{fmt_s(le['p50_s'])} | {fmt_s(le['p99_s'])} |")
        print()
        print("latency   of OK calls, one attempt, call start to OK status; 'with retries' from the first "
              "attempt, back-offs included")
        print("retries   most 'server busy' answers before one OK: "
              + ", ".join(f"{cls} {c['retries_max']}" for cls, c in r["per_class"].items() if cls != "over")
              + f"; longest wait with retries {fmt_s(le['max_s'])} s")
        print(f"busy      RESOURCE_EXHAUSTED 'server busy' answered in p50 {fmt_s(r['busy_reply_s']['p50_s'])} s, "
              f"p99 {fmt_s(r['busy_reply_s']['p99_s'])} s, max {fmt_s(r['busy_reply_s']['max_s'])} s; "
              f"element budget refused in max {fmt_s(r['budget_reply_s']['max_s'])} s")
        mem = r["memory"]
        print(f"memory    peak RSS {mib(mem.get('peak_rss_kb_vmhwm'))} MiB (VmHWM, whole run); highest sample "
              f"{mib(mem.get('max_sampled_rss_kb'))} MiB; {mem['samples']} samples every {mem['interval_s']:g} s")
        print(f"          RSS at warm-up end ({args.warmup:g} s) {mib(mem.get('rss_at_warmup_end_kb'))} MiB, "
              f"at the end "
              f"{mib(mem.get('rss_at_end_kb'))} MiB")
        if "growth_kb" in mem:
            print(f"          highest RSS in the {mem['window_s']:g} s after warm-up "
                  f"{mib(mem['warm_window_max_kb'])} MiB, in the last {mem['window_s']:g} s "
                  f"{mib(mem['end_window_max_kb'])} MiB: growth {mem['growth_kb'] / 1024:+.1f} MiB "
                  f"(bound {mem['bound_kb'] / 1024:.1f} MiB); medians {mib(mem['warm_window_median_kb'])} -> "
                  f"{mib(mem['end_window_median_kb'])} MiB")
        if "slope_mib_per_min" in mem:
            print(f"          trend after warm-up {mem['slope_mib_per_min']:+.2f} MiB/min (least squares)")
        print(f"          idle {mib(mem.get('idle_after_calibration_kb'))} MiB after calibration, "
              f"{mib(mem.get('idle_after_load_kb'))} MiB after the load")
        a = r["after"]
        print(f"after     health {a.get('health')}, gauges {a.get('gauges')}, server Generate calls by code "
              f"{a.get('server_generate_calls')}, exit {a.get('exit')} on SIGTERM")
        print(f"          server log lines by level {a.get('log_lines_by_level')}, "
              f"{a.get('distinct_peers')} distinct client connections")
        if a.get("accounting"):
            ac = a["accounting"]
            print(f"          of the {ac['clients']['CANCELLED']} calls cancelled by the clients the server ended "
                  f"{ac['server'].get('CANCELLED', 0)} as CANCELLED, {ac['cancelled_ended_ok_on_server']} as OK "
                  f"(already done), {ac['cancelled_ended_busy_on_server']} as RESOURCE_EXHAUSTED (busy), and "
                  f"{ac['cancelled_never_reached_server']} never reached it")
    print()
    if failures:
        print(f"FAILED: {len(failures)} check(s) failed" + (" (first 30 printed above)" if len(failures) > 30 else ""))
        for f in failures[:10]:
            print(f"  - {f}")
    else:
        print("PASSED: no crash, no status beyond OK / CANCELLED (cancelled by the client) / RESOURCE_EXHAUSTED, "
              "every stream complete and consistent, RSS flat once warm")
    if args.json:
        out = {"info": info, "options": {k: v for k, v in vars(args).items() if k != "json"}, "results": results,
               "failures": failures, "passed": not failures}
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1, default=str)
        print(f"wrote {args.json}")
    if work_dir and not args.work and not args.keep:
        shutil.rmtree(work_dir, ignore_errors=True)
    elif work_dir:
        print(f"work directory (server log, stubs): {work_dir}")
    return 1 if failures else 0


def parse_mix(text):
    parts = [float(x) for x in text.split(",")]
    if len(parts) != 3 or any(p < 0 for p in parts) or sum(parts) <= 0:
        raise argparse.ArgumentTypeError("--mix wants three weights small,medium,large")
    return parts


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--server", required=True, help="the hexmesh-server binary")
    ap.add_argument("--clients", type=int, default=16, help="concurrent clients (default 16)")
    ap.add_argument("--seconds", type=float, default=120, help="how long clients start new calls (default 120)")
    ap.add_argument("--warmup", type=float, default=20, help="seconds before memory counts as warm (default 20)")
    ap.add_argument("--window", type=float, default=0,
                    help="RSS comparison windows in s (default: (seconds - warmup) / 4, 5 to 20)")
    ap.add_argument("--mix", type=parse_mix, default=[0.5, 0.3, 0.2],
                    help="weights of small,medium,large requests (default 0.5,0.3,0.2)")
    ap.add_argument("--over-fraction", type=float, default=0.02,
                    help="weight of requests over --max-elements, expected RESOURCE_EXHAUSTED (default 0.02)")
    ap.add_argument("--cancel-fraction", type=float, default=0.10, help="calls cancelled (default 0.10)")
    ap.add_argument("--cancel-max-delay", type=float, default=1.0,
                    help="delay-cancelled calls wait uniform(0, this) s (default 1.0)")
    ap.add_argument("--backoff-min", type=float, default=0.05, help="back-off after 'server busy', s")
    ap.add_argument("--backoff-max", type=float, default=0.25)
    ap.add_argument("--max-concurrent", type=int, default=2, help="server --max-concurrent (default 2)")
    ap.add_argument("--max-queued", type=int, default=2, help="server --max-queued (default 2)")
    ap.add_argument("--max-elements", type=int, default=1000000, help="server --max-elements (default 1000000)")
    ap.add_argument("--server-arg", action="append", default=[], help="an extra server argument (repeatable)")
    ap.add_argument("--call-timeout", type=float, default=120, help="deadline of each call, s (default 120)")
    ap.add_argument("--rss-growth-mb", type=float, default=50, help="allowed RSS growth, MiB (default 50)")
    ap.add_argument("--rss-growth-pct", type=float, default=20,
                    help="or percent of the warm RSS, whichever is larger (default 20)")
    ap.add_argument("--sample-interval", type=float, default=0.5, help="RSS sampling period, s (default 0.5)")
    ap.add_argument("--seed", type=int, default=20261214)
    ap.add_argument("--commit", help="the commit the server was built from, for the summary")
    ap.add_argument("--json", help="write the summary as JSON to this file")
    ap.add_argument("--work", help="work directory (server log, stubs); default a temporary one, removed")
    ap.add_argument("--keep", action="store_true", help="keep the temporary work directory")
    args = ap.parse_args()
    if args.clients < 1 or args.seconds <= 0 or args.warmup < 0:
        ap.error("--clients >= 1, --seconds > 0, --warmup >= 0")
    if not os.access(args.server, os.X_OK):
        print(f"load_test.py: {args.server}: not an executable", file=sys.stderr)
        sys.exit(2)
    try:
        rc = run(args)
    except SetupError as e:
        print(f"load_test.py: setup: {e}", file=sys.stderr)
        rc = 2
    sys.exit(rc)


if __name__ == "__main__":
    main()
