#!/usr/bin/python3
"""End-to-end tests of client-side balancing over several hexmesh-server replicas, one case
per ctest test:

    replicas_test.py --cli build/client/hexmesh --server build/server/hexmesh-server \
                     --work DIR CASE

Three replicas on free loopback ports (server_test.py's harness), each with --metrics-listen;
the `hexmesh` CLI reaches them with `--server ipv4:A,B,C --lb round_robin`. Calls per replica
are read from each one's hexmesh_calls_total. Prints "N passed, M failed" and exits non-zero
when a check fails.
"""
import concurrent.futures
import os
import re
import signal
import sys
import threading
import time
import urllib.request

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import server_test as st  # noqa: E402  (the server harness, models and helpers)

MID = st.model("mid", base=12, size=1.5, radius=40)  # ~530k hexes, ~0.5 s alone


def metrics(server):
    """The replica's metrics as {name{labels}: value}; {} when it does not answer."""
    try:
        text = urllib.request.urlopen(f"http://{server.metrics}/metrics", timeout=5).read().decode()
    except OSError:
        return {}
    values = {}
    for line in text.splitlines():
        if line and not line.startswith("#"):
            key, _, value = line.rpartition(" ")
            values[key] = float(value)
    return values


def ok_calls(server):
    return int(metrics(server).get('hexmesh_calls_total{code="OK",method="Generate"}', 0))


def replicas(c, *args):
    return [c.start_server("--metrics-listen", "127.0.0.1:0", *args, name=f"replica{i}") for i in range(3)]


def target(servers):
    return "ipv4:" + ",".join(s.addr for s in servers)


def references(c, models):
    refs = []
    for m in models:
        mp = c.write_json(f"{m['name']}.json", m)
        ref = c.path(f"{m['name']}.ref.msh")
        r = c.run(["mesh", mp, "--local", "--binary", "-o", ref, "-q"])
        c.check(r.returncode == 0, f"local reference {m['name']}: exit {r.returncode}")
        with open(ref, "rb") as f:
            refs.append((mp, f.read()))
    return refs


def run_calls(c, refs, calls, clients, args, quiet=True):
    """`calls` mesh calls from `clients` threads at once; [(index, exit, same mesh, stderr)]."""
    def one(i):
        mp, data = refs[i % len(refs)]
        out = c.path(f"call{i}.msh")
        r = c.run(["mesh", mp, *args, "--binary", "-o", out, *(["-q"] if quiet else [])], quiet=True, timeout=300)
        same = False
        if r.returncode == 0:
            with open(out, "rb") as f:
                same = f.read() == data
            os.remove(out)
        return i, r.returncode, same, r.stderr.strip()

    with concurrent.futures.ThreadPoolExecutor(max_workers=clients) as pool:
        return list(pool.map(one, range(calls)))


# -- cases ------------------------------------------------------------------------------

def case_round_robin(c):
    """30 calls (5 at a time) with --lb round_robin over 3 replicas: every call correct and
    every replica used; pick_first (the default) keeps to the first address; a dns:///
    target works."""
    servers = replicas(c)
    refs = references(c, st.TINY)
    t0 = time.time()
    results = run_calls(c, refs, 30, 5, ["--server", target(servers), "--lb", "round_robin"])
    print(f"  30 calls in {time.time() - t0:.1f} s", flush=True)
    for i, rc, same, err in results:
        c.check(rc == 0 and same, f"call {i}: exit {rc}, same mesh {same}: {err}")
    counts = [ok_calls(s) for s in servers]
    print(f"  calls per replica (round_robin): {counts}", flush=True)
    c.check(sum(counts) == 30, f"the replicas served {sum(counts)} calls, expected 30: {counts}")
    c.check(min(counts) >= 2, f"a replica got fewer than 2 of 30 round_robin calls: {counts}")

    results = run_calls(c, refs, 6, 2, ["--server", target(servers)])
    c.check(all(rc == 0 and same for _, rc, same, _ in results), f"pick_first calls: {results}")
    after = [ok_calls(s) for s in servers]
    print(f"  after 6 pick_first calls: {after}", flush=True)
    c.check(after[0] == counts[0] + 6 and after[1:] == counts[1:],
            f"pick_first did not keep to the first address: {counts} -> {after}")

    port = servers[1].addr.rsplit(":", 1)[1]
    r = c.run(["mesh", refs[0][0], "--server", f"dns:///localhost:{port}", "-q"])
    c.check(r.returncode == 0 and ok_calls(servers[1]) == after[1] + 1, f"dns:///localhost:{port}: exit {r.returncode}")
    for s in servers:
        c.check(s.stop() == 0, f"{s.addr}: server exit code")


def case_kill_replica(c):
    """One of 3 replicas is SIGKILLed while calls are being meshed on it: every one of 24
    calls (6 at a time, round_robin) still exits 0 with the --local mesh; the calls that were
    on the dead replica are started again on another (the CLI says so on stderr)."""
    servers = replicas(c, "--max-concurrent", "2", "--max-queued", "8")
    victim = servers[1]
    refs = references(c, [MID, st.SMALL])
    state = {"killed": None}

    def killer():
        deadline = time.time() + 120
        while time.time() < deadline:
            done = sum(ok_calls(s) for s in servers)
            m = metrics(victim)
            if done >= 3 and m.get("hexmesh_calls_in_flight", 0) >= 1 and m.get("hexmesh_workers_busy", 0) >= 1:
                before = int(m.get('hexmesh_calls_total{code="OK",method="Generate"}', 0))
                victim.proc.send_signal(signal.SIGKILL)
                state["killed"] = (time.time(), int(m["hexmesh_calls_in_flight"]), before)
                return
            time.sleep(0.02)

    t = threading.Thread(target=killer)
    t.start()
    t0 = time.time()
    results = run_calls(c, refs, 24, 6, ["--server", target(servers), "--lb", "round_robin"], quiet=False)
    t.join()
    print(f"  24 calls in {time.time() - t0:.1f} s", flush=True)
    if not c.check(state["killed"] is not None, "the victim never had a call in flight to kill"):
        return
    when, in_flight, victim_ok = state["killed"]
    c.check(victim.proc.wait(timeout=10) == -signal.SIGKILL, "the victim was not killed")
    print(f"  killed {victim.addr} {when - t0:.1f} s in, with {in_flight} call(s) in flight and "
          f"{victim_ok} done", flush=True)
    for i, rc, same, err in results:
        c.check(rc == 0 and same, f"call {i}: exit {rc}, same mesh {same}: {err[-500:]}")
    retried = [(i, err) for i, _, _, err in results if "retrying on a new call" in err]
    print(f"  calls started again by the CLI: {len(retried)}", flush=True)
    for i, err in retried:
        print(f"    call {i}: {err.splitlines()[0][:200]}", flush=True)
    c.check(len(retried) >= 1, "no call was retried after the kill (it had calls in flight)")
    survivors = [ok_calls(s) for s in (servers[0], servers[2])]
    print(f"  OK calls: survivors {survivors}, the victim before its death {victim_ok}", flush=True)
    c.check(sum(survivors) + victim_ok >= 24, f"calls unaccounted for: {survivors} + {victim_ok} < 24")
    c.check(min(survivors) >= 1, f"a surviving replica got no call: {survivors}")
    for s in (servers[0], servers[2]):
        c.check(s.stop() == 0, f"{s.addr}: server exit code")


def case_max_connection_age(c):
    """--max-connection-age-seconds 1: a long-lived channel is moved to new connections (the
    server's calls come from several client ports), and a call longer than the age still
    completes within the grace."""
    import grpc
    from google.protobuf import json_format
    s = c.start_server("--max-connection-age-seconds", "1", "--max-connection-age-grace-seconds", "60")
    mesh_pb2, _, stubs = st.proto_stubs(c)
    request = json_format.Parse(st.json.dumps(st.TINY[0]), mesh_pb2.MeshRequest())
    with grpc.insecure_channel(s.addr) as channel:
        stub = stubs.MeshServiceStub(channel)
        t0 = time.time()
        calls = 0
        while time.time() - t0 < 3.5:
            stub.Recognize(request, timeout=30)
            calls += 1
            time.sleep(0.05)
    peers = {m.group(1) for m in (re.search(r"peer=(\S+)", x) for x in s.call_lines()) if m}
    print(f"  {calls} calls on one channel in 3.5 s came from {len(peers)} connections", flush=True)
    c.check(len(peers) >= 2, f"one connection for 3.5 s with a 1 s max age: {peers}")
    lp = c.write_json("long.json", st.LONG)
    r = c.run(["mesh", lp, "--server", s.addr, "--stats-json", c.path("long.stats.json")])
    c.check(r.returncode == 0, f"a call longer than the connection age: exit {r.returncode}")
    c.check(r.seconds > 1.5, f"the long call took only {r.seconds:.2f} s: not longer than the age")
    c.check("retrying" not in r.stderr, f"the long call was retried: {r.stderr}")
    c.check(s.stop() == 0, "server exit code")


CASES = {name[len("case_"):]: fn for name, fn in globals().items() if name.startswith("case_")}


if __name__ == "__main__":
    st.main(__doc__, CASES)
