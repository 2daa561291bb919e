#!/usr/bin/python3
"""End-to-end tests of hexmesh-server's TLS, mutual TLS and bearer tokens, one case per
ctest test:

    security_test.py --cli build/client/hexmesh --server build/server/hexmesh-server \
                     --work DIR CASE

A CA, a server certificate (SAN IP:127.0.0.1, DNS:localhost), a client certificate and a
second, unrelated CA are made with /usr/bin/openssl at test time in DIR/pki. The servers
run on free loopback ports (server_test.py's harness); the `hexmesh` CLI is the client.
Prints "N passed, M failed" and exits non-zero when a check fails.
"""
import json
import os
import signal
import subprocess
import sys
import time
import urllib.request

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import server_test as st  # noqa: E402  (the server harness, models and helpers)

CALL = st.CALL
UNIMPLEMENTED, UNAVAILABLE, UNAUTHENTICATED, RESOURCE_EXHAUSTED = 12, 14, 16, 8
OPENSSL = "/usr/bin/openssl"
TOKEN = "hx-7f3a9c1e5b2d4f60a8e1c3b5d7f9a2c4"


# -- certificates -----------------------------------------------------------------------

def openssl(*args, cwd):
    r = subprocess.run([OPENSSL, *args], cwd=cwd, capture_output=True, text=True, timeout=60)
    if r.returncode != 0:
        raise RuntimeError(f"openssl {' '.join(args)}: {r.stderr}")


def make_pki(c):
    """ca.crt, server.{crt,key} (127.0.0.1 and localhost), client.{crt,key} (clientAuth),
    and other-ca.crt with other-client.{crt,key}, signed by an unrelated CA."""
    d = c.path("pki")
    os.makedirs(d, exist_ok=True)
    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
    for ca in ("ca", "other-ca"):
        openssl("req", "-x509", *ec, "-keyout", f"{ca}.key", "-out", f"{ca}.crt", "-days", "2",
                "-subj", f"/CN=hexmesh test {ca}", cwd=d)
    with open(os.path.join(d, "server.ext"), "w") as f:
        f.write("subjectAltName=IP:127.0.0.1,DNS:localhost\nextendedKeyUsage=serverAuth\n")
    with open(os.path.join(d, "client.ext"), "w") as f:
        f.write("extendedKeyUsage=clientAuth\n")
    for name, ca, ext in (("server", "ca", "server.ext"), ("client", "ca", "client.ext"),
                          ("other-client", "other-ca", "client.ext")):
        openssl("req", *ec, "-keyout", f"{name}.key", "-out", f"{name}.csr", "-subj", f"/CN=hexmesh {name}", cwd=d)
        openssl("x509", "-req", "-in", f"{name}.csr", "-CA", f"{ca}.crt", "-CAkey", f"{ca}.key",
                "-CAcreateserial", "-out", f"{name}.crt", "-days", "2", "-extfile", ext, cwd=d)
    return lambda name: os.path.join(d, name)


def token_file(c, name, text):
    p = c.path(name)
    with open(p, "w") as f:
        f.write(text)
    return p


def tls_server_args(pki, mutual=False):
    args = ["--tls-cert", pki("server.crt"), "--tls-key", pki("server.key")]
    if mutual:
        args += ["--tls-client-ca", pki("ca.crt")]
    return args


def reference(c, m):
    """The model's file and its --local binary .msh bytes."""
    mp = c.write_json(f"{m['name']}.json", m)
    ref = c.path(f"{m['name']}.ref.msh")
    r = c.run(["mesh", mp, "--local", "--binary", "-o", ref, "-q"])
    c.check(r.returncode == 0, f"local reference {m['name']}: exit {r.returncode}")
    with open(ref, "rb") as f:
        return mp, f.read()


def mesh_ok(c, mp, data, args, what, env=None):
    out = c.path("out.msh")
    if os.path.exists(out):
        os.remove(out)
    r = c.run(["mesh", mp, *args, "--binary", "-o", out, "-q"], env=env)
    same = False
    if r.returncode == 0:
        with open(out, "rb") as f:
            same = f.read() == data
    c.check(r.returncode == 0 and same, f"{what}: exit {r.returncode}, same mesh as --local: {same}")
    return r


def refused(c, r, code, words, what):
    """The CLI exited 64 + code with every one of `words` on stderr."""
    c.check(r.returncode == CALL + code, f"{what}: exit {r.returncode}, expected {CALL + code}")
    for w in words:
        c.check(w in r.stderr, f"{what}: {w!r} not on stderr: {r.stderr.strip()}")


def no_token_env():
    return {k: v for k, v in os.environ.items() if k not in ("HEXMESH_TOKEN", "HEXMESH_SERVER")}


# -- cases ------------------------------------------------------------------------------

def case_tls(c):
    """A TLS server: a plaintext client fails (exit 78, a hint to pass --tls-ca), --tls-ca
    of the right CA works (the same mesh as --local, by IP and by name), of another CA fails."""
    pki = make_pki(c)
    mp, data = reference(c, st.SMALL)
    s = c.start_server(*tls_server_args(pki))
    port = s.addr.rsplit(":", 1)[1]
    r = c.run(["health", "--server", s.addr])
    refused(c, r, UNAVAILABLE, ["UNAVAILABLE", "--tls-ca"], "plaintext health against TLS")
    r = c.run(["mesh", mp, "--server", s.addr, "-q"])
    refused(c, r, UNAVAILABLE, ["UNAVAILABLE", "--tls-ca"], "plaintext mesh against TLS")
    c.check(not [x for x in s.call_lines()], "a plaintext call reached the service")
    r = c.run(["health", "--server", s.addr, "--tls-ca", pki("ca.crt")])
    c.check(r.returncode == 0 and "SERVING" in r.stdout, f"TLS health: exit {r.returncode} {r.stdout}")
    mesh_ok(c, mp, data, ["--server", s.addr, "--tls-ca", pki("ca.crt")], "TLS mesh by IP")
    mesh_ok(c, mp, data, ["--server", f"localhost:{port}", "--tls-ca", pki("ca.crt")], "TLS mesh by name")
    r = c.run(["recognize", mp, "--server", s.addr, "--tls-ca", pki("ca.crt"), "-o", c.path("small.drm.json")])
    c.check(r.returncode == 0, f"TLS recognize: exit {r.returncode}")
    r = c.run(["mesh", mp, "--server", s.addr, "--tls-ca", pki("other-ca.crt"), "-q"])
    refused(c, r, UNAVAILABLE, ["UNAVAILABLE", "TLS handshake"], "TLS with an unrelated CA")
    oks = [x for x in s.call_lines() if st.call_status_of(x) == "OK"]
    c.check(len(oks) == 3, f"{len(oks)} OK calls in the server log, expected 3")
    c.check("tls=on" in s.log(), "the server does not log tls=on")
    c.check(s.stop() == 0, "server exit code")


def case_mtls(c):
    """--tls-client-ca: a client without a certificate fails, one with a certificate of an
    unrelated CA fails, one with the CA's client certificate works."""
    pki = make_pki(c)
    mp, data = reference(c, st.SMALL)
    s = c.start_server(*tls_server_args(pki, mutual=True))
    tls = ["--server", s.addr, "--tls-ca", pki("ca.crt")]
    r = c.run(["mesh", mp, *tls, "-q"])
    refused(c, r, UNAVAILABLE, ["UNAVAILABLE", "--tls-cert"], "mTLS without a client certificate")
    r = c.run(["health", *tls])
    refused(c, r, UNAVAILABLE, ["UNAVAILABLE"], "mTLS health without a client certificate")
    r = c.run(["mesh", mp, *tls, "--tls-cert", pki("other-client.crt"), "--tls-key", pki("other-client.key"), "-q"])
    refused(c, r, UNAVAILABLE, ["UNAVAILABLE"], "mTLS with an unrelated CA's client certificate")
    c.check(not s.call_lines(), f"a call without a valid client certificate reached the service: {s.call_lines()}")
    mine = [*tls, "--tls-cert", pki("client.crt"), "--tls-key", pki("client.key")]
    mesh_ok(c, mp, data, mine, "mTLS mesh with the client certificate")
    r = c.run(["health", *mine])
    c.check(r.returncode == 0 and "SERVING" in r.stdout, f"mTLS health: exit {r.returncode}")
    c.check("tls=mutual" in s.log(), "the server does not log tls=mutual")
    c.check(s.stop() == 0, "server exit code")


def case_token(c):
    """--auth-token-file: no token and a wrong one get UNAUTHENTICATED (exit 80, naming what
    to pass), for Generate and Recognize; the right one works from a file (trailing newline)
    and from $HEXMESH_TOKEN; health needs none; the refusals are logged and counted."""
    mp, data = reference(c, st.SMALL)
    server_token = token_file(c, "server.token", TOKEN + "\n")
    s = c.start_server("--auth-token-file", server_token, "--metrics-listen", "127.0.0.1:0")
    env = no_token_env()
    base = ["--server", s.addr]
    r = c.run(["mesh", mp, *base, "-q"], env=env)
    refused(c, r, UNAUTHENTICATED, ["UNAUTHENTICATED", "--auth-token-file", "$HEXMESH_TOKEN"], "mesh without a token")
    r = c.run(["recognize", mp, *base, "-o", c.path("x.drm.json")], env=env)
    refused(c, r, UNAUTHENTICATED, ["UNAUTHENTICATED"], "recognize without a token")
    c.check(not os.path.exists(c.path("x.drm.json")), "a refused recognize wrote its output")
    wrong = token_file(c, "wrong.token", TOKEN[:-1] + "5\n")
    r = c.run(["mesh", mp, *base, "--auth-token-file", wrong, "-q"], env=env)
    refused(c, r, UNAUTHENTICATED, ["UNAUTHENTICATED", "invalid token"], "mesh with a wrong token file")
    prefix = token_file(c, "prefix.token", TOKEN[:8])
    r = c.run(["mesh", mp, *base, "--auth-token-file", prefix, "-q"], env=env)
    refused(c, r, UNAUTHENTICATED, ["invalid token"], "mesh with a prefix of the token")
    r = c.run(["mesh", mp, *base, "-q"], env=dict(env, HEXMESH_TOKEN="nope"))
    refused(c, r, UNAUTHENTICATED, ["invalid token"], "mesh with a wrong $HEXMESH_TOKEN")
    right = token_file(c, "client.token", TOKEN + "\n")
    mesh_ok(c, mp, data, [*base, "--auth-token-file", right], "mesh with the token file", env=env)
    mesh_ok(c, mp, data, base, "mesh with $HEXMESH_TOKEN", env=dict(env, HEXMESH_TOKEN=TOKEN))
    r = c.run(["recognize", mp, *base, "--auth-token-file", right, "-o", c.path("ok.drm.json")], env=env)
    c.check(r.returncode == 0, f"recognize with the token: exit {r.returncode}")
    # --auth-token-file wins over $HEXMESH_TOKEN
    r = c.run(["mesh", mp, *base, "--auth-token-file", wrong, "-q"], env=dict(env, HEXMESH_TOKEN=TOKEN))
    refused(c, r, UNAUTHENTICATED, ["invalid token"], "--auth-token-file over $HEXMESH_TOKEN")
    for service in ([], ["--service", "hexmesh.v1.MeshService"]):
        r = c.run(["health", *base, *service], env=env)
        c.check(r.returncode == 0 and "SERVING" in r.stdout, f"health {service} without a token: exit {r.returncode}")

    # The metadata itself, from a Python client: the scheme is case-insensitive, others fail.
    import grpc
    from google.protobuf import json_format
    mesh_pb2, _, stubs = st.proto_stubs(c)
    request = json_format.Parse(json.dumps(st.SMALL), mesh_pb2.MeshRequest())
    with grpc.insecure_channel(s.addr) as channel:
        stub = stubs.MeshServiceStub(channel)
        for md, want in (((("authorization", "bearer " + TOKEN),), grpc.StatusCode.OK),
                         ((("authorization", "Basic " + TOKEN),), grpc.StatusCode.UNAUTHENTICATED),
                         ((("authorization", "Bearer"),), grpc.StatusCode.UNAUTHENTICATED),
                         ((("x-token", TOKEN),), grpc.StatusCode.UNAUTHENTICATED)):
            try:
                stub.Recognize(request, metadata=md, timeout=30)
                got = grpc.StatusCode.OK
            except grpc.RpcError as e:
                got = e.code()
            c.check(got == want, f"Recognize with metadata {md[0][0]}: {md[0][1][:12]}...: {got}, expected {want}")

    statuses = [st.call_status_of(x) for x in s.call_lines()]
    print(f"  server call statuses: {statuses}", flush=True)
    c.check(statuses.count("UNAUTHENTICATED") == 9 and statuses.count("OK") == 4,
            f"expected 9 UNAUTHENTICATED and 4 OK call lines: {statuses}")
    c.check(TOKEN not in s.log(), "the token appears in the server log")
    text = urllib.request.urlopen(f"http://{s.metrics}/metrics", timeout=10).read().decode()
    c.check('hexmesh_calls_total{code="UNAUTHENTICATED",method="Generate"} 5' in text,
            "metrics do not count 5 UNAUTHENTICATED Generate calls")
    c.check(s.stop() == 0, "server exit code")


def case_budgets_with_auth(c):
    """With mutual TLS and a token on, the service's budgets hold: --max-elements and
    --max-request-bytes give RESOURCE_EXHAUSTED (exit 72), a full pool too; without the
    token the same requests are UNAUTHENTICATED first."""
    pki = make_pki(c)
    server_token = token_file(c, "server.token", TOKEN + "\n")
    tiny_mp, tiny = reference(c, st.TINY[0])
    s = c.start_server(*tls_server_args(pki, mutual=True), "--auth-token-file", server_token,
                       "--max-elements", "50000", "--max-request-bytes", "4096")
    client = ["--server", s.addr, "--tls-ca", pki("ca.crt"), "--tls-cert", pki("client.crt"),
              "--tls-key", pki("client.key")]
    auth = [*client, "--auth-token-file", token_file(c, "client.token", TOKEN)]
    env = no_token_env()
    sp = c.write_json("small.json", st.SMALL)  # ~88k hexes > 50000
    r = c.run(["mesh", sp, *auth, "-q"], env=env)
    refused(c, r, RESOURCE_EXHAUSTED, ["RESOURCE_EXHAUSTED", "50000"], "over --max-elements with auth")
    r = c.run(["mesh", sp, *client, "-q"], env=env)
    refused(c, r, UNAUTHENTICATED, ["UNAUTHENTICATED"], "over --max-elements without the token")
    bp = c.write_json("big_request.json", dict(st.TINY[0], name="x" * 5000))
    r = c.run(["mesh", bp, *auth, "-q"], env=env)
    refused(c, r, RESOURCE_EXHAUSTED, ["RESOURCE_EXHAUSTED"], "over --max-request-bytes with auth")
    mesh_ok(c, tiny_mp, tiny, auth, "under the budgets with auth", env=env)
    c.check(s.stop() == 0, "server exit code")

    # A full pool: one worker, no queue, a long call in flight.
    s = c.start_server(*tls_server_args(pki, mutual=True), "--auth-token-file", server_token,
                       "--max-concurrent", "1", "--max-queued", "0", name="busy")
    auth[1] = s.addr
    lp = c.write_json("long.json", st.LONG)
    p = subprocess.Popen([c.cli, "mesh", lp, *auth, "--progress", "json"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL, env=env)
    c.check(c.wait_for_progress(p, {"validate", "recognize", "refine"}) is not None, "the long call did not start")
    r = c.run(["mesh", tiny_mp, *auth, "-q"], env=env)
    refused(c, r, RESOURCE_EXHAUSTED, ["busy"], "a full pool with auth")
    p.send_signal(signal.SIGINT)
    c.check(p.wait(timeout=10) == 130, "the long call was not cancelled")
    c.check(s.stop() == 0, "server exit code")


def case_health_listen(c):
    """--health-listen: a plaintext port that serves only grpc.health.v1, without a token,
    next to a mutual-TLS + token port (what kubelet's gRPC probes need); it follows the
    drain (NOT_SERVING after SIGTERM) and does not serve MeshService."""
    pki = make_pki(c)
    server_token = token_file(c, "server.token", TOKEN)
    s = c.start_server(*tls_server_args(pki, mutual=True), "--auth-token-file", server_token,
                       "--health-listen", "127.0.0.1:0", "--grace-seconds", "60")
    c.check(s.health is not None and s.health != s.addr, f"no 'health on' line: {s.health}")
    env = no_token_env()
    for service in ([], ["--service", "hexmesh.v1.MeshService"]):
        r = c.run(["health", "--server", s.health, *service], env=env)
        c.check(r.returncode == 0 and "SERVING" in r.stdout, f"plaintext health {service}: exit {r.returncode}")
    sp = c.write_json("small.json", st.SMALL)
    r = c.run(["mesh", sp, "--server", s.health, "-q", "--auth-token-file", server_token], env=env)
    refused(c, r, UNIMPLEMENTED, ["UNIMPLEMENTED"], "MeshService on the health port")
    auth = ["--server", s.addr, "--tls-ca", pki("ca.crt"), "--tls-cert", pki("client.crt"),
            "--tls-key", pki("client.key"), "--auth-token-file", server_token]
    lp = c.write_json("long.json", st.LONG)
    p = subprocess.Popen([c.cli, "mesh", lp, *auth, "--binary", "-o", c.path("long.msh"), "--progress", "json"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL, env=env)
    c.check(c.wait_for_progress(p, {"refine", "build"}) is not None, "the long call did not start")
    s.proc.send_signal(signal.SIGTERM)
    time.sleep(0.3)
    r = c.run(["health", "--server", s.health], env=env)
    c.check(r.returncode == CALL + UNAVAILABLE and "NOT_SERVING" in r.stdout,
            f"health port while draining: exit {r.returncode} {r.stdout}")
    c.check(p.poll() is None, "the long call ended before the check")
    try:
        p.communicate(timeout=120)
        rc = p.returncode
    except subprocess.TimeoutExpired:
        p.kill()
        rc = "timeout"
    c.check(rc == 0, f"the call in flight during the drain: exit {rc}")
    try:
        src = s.proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        src = "still running"
    c.check(src == 0, f"server exit {src}, expected 0")


def case_bad_flags(c):
    """Flags that do not go together or files that cannot be used: the server exits 2 with a
    message naming the flag and the file, before it listens; so does the CLI."""
    pki = make_pki(c)
    empty = token_file(c, "empty.token", "")
    newline = token_file(c, "newline.token", "\n")
    spaced = token_file(c, "spaced.token", "two words\n")
    not_pem = token_file(c, "not.pem", "hello\n")
    missing = c.path("missing.pem")
    cert, key = pki("server.crt"), pki("server.key")
    server_cases = [
        (["--tls-cert", cert], ["--tls-cert", "--tls-key"]),
        (["--tls-key", key], ["--tls-key", "--tls-cert"]),
        (["--tls-client-ca", pki("ca.crt")], ["--tls-client-ca"]),
        (["--tls-cert", missing, "--tls-key", key], ["--tls-cert", missing, "cannot read"]),
        (["--tls-cert", cert, "--tls-key", not_pem], ["--tls-key", not_pem, "not a PEM"]),
        (["--tls-cert", cert, "--tls-key", pki("client.key")], ["--tls-key", "not the private key"]),
        (["--tls-cert", cert, "--tls-key", key, "--tls-client-ca", missing], ["--tls-client-ca", "cannot read"]),
        (["--auth-token-file", empty], ["--auth-token-file", empty, "empty"]),
        (["--auth-token-file", newline], ["--auth-token-file", "empty"]),
        (["--auth-token-file", spaced], ["--auth-token-file", "space"]),
        (["--auth-token-file", missing], ["--auth-token-file", "cannot read"]),
        (["--health-listen", "nowhere"], ["--health-listen", "host:port"]),
    ]
    for args, words in server_cases:
        t0 = time.time()
        r = subprocess.run([c.server_bin, "--listen", "127.0.0.1:0", *args], capture_output=True, text=True,
                           timeout=30, stdin=subprocess.DEVNULL)
        print(f"$ hexmesh-server {' '.join(args)}\n  -> exit {r.returncode}: {r.stderr.strip()}", flush=True)
        c.check(r.returncode == 2, f"server {args}: exit {r.returncode}, expected 2")
        c.check("listening" not in r.stdout, f"server {args} listened before failing")
        c.check(time.time() - t0 < 5, f"server {args} took {time.time() - t0:.1f} s to fail")
        for w in words:
            c.check(w in r.stderr, f"server {args}: {w!r} not in the message: {r.stderr.strip()}")
    sp = c.write_json("small.json", st.SMALL)
    env = no_token_env()
    client_cases = [
        (["--tls-cert", pki("client.crt")], ["--tls-cert", "--tls-key"]),
        (["--tls-key", pki("client.key")], ["--tls-key", "--tls-cert"]),
        (["--tls-ca", missing], ["--tls-ca", missing, "cannot read"]),
        (["--tls-ca", not_pem], ["--tls-ca", "not PEM"]),
        (["--auth-token-file", empty], ["--auth-token-file", "empty"]),
        (["--auth-token-file", missing], ["--auth-token-file", "cannot read"]),
        (["--lb", "random"], ["--lb"]),
    ]
    for args, words in client_cases:
        for cmd in (["mesh", sp, "-q"], ["health"]):
            r = c.run([*cmd, "--server", "127.0.0.1:1", *args], env=env)
            c.check(r.returncode == 2, f"hexmesh {cmd[0]} {args}: exit {r.returncode}, expected 2")
            for w in words:
                c.check(w in r.stderr, f"hexmesh {cmd[0]} {args}: {w!r} not in the message: {r.stderr.strip()}")
    r = c.run(["mesh", sp, "-q", "--server", "127.0.0.1:1,127.0.0.1:2"], env=env)
    c.check(r.returncode == 2 and "ipv4:" in r.stderr, f"an address list without ipv4: exit {r.returncode}")
    r = c.run(["mesh", sp, "-q", "--server", "127.0.0.1:1"], env=dict(env, HEXMESH_TOKEN="two words"))
    c.check(r.returncode == 2 and "$HEXMESH_TOKEN" in r.stderr, f"a bad $HEXMESH_TOKEN: exit {r.returncode}")


CASES = {name[len("case_"):]: fn for name, fn in globals().items() if name.startswith("case_")}


if __name__ == "__main__":
    st.main(__doc__, CASES)
