#!/usr/bin/python3
"""Turns one benchmark run directory (written by bench/run.sh) into the results table.

    report.py RUN_DIR OUT.md [--json OUT.json]

RUN_DIR holds, per tool T in (hexmesh, gmsh) and run i = 1..N: T.i.time (`/usr/bin/time -v`
output) and T.i.stat0 / T.i.stat1 (the first line of /proc/stat before / after it), plus
hexmesh.stats.json (hexmesh's quality report), gmsh.result.i.json (gmsh_mesh.py's own
figures), T.msh.json (msh_stats.py of T's last .msh file) and env.json (the machine).
Prints the table on stdout and writes OUT.md (and OUT.json).
"""

import argparse
import json
import os
import re
import statistics
import sys

RATE_TARGET = 20.0        # hexmesh hexes/s over gmsh hexes/s
BYTES_PER_HEX_TARGET = 200.0


def parse_time_v(path):
    text = open(path).read()

    def field(label):
        m = re.search(r"^\s*" + re.escape(label) + r":\s*(.+)$", text, re.M)
        if not m:
            sys.exit(f"report.py: {path}: no '{label}' line")
        return m.group(1).strip()

    wall = 0.0
    for part in field("Elapsed (wall clock) time (h:mm:ss or m:ss)").split(":"):
        wall = wall * 60 + float(part)
    return {"wall": wall, "user": float(field("User time (seconds)")),
            "sys": float(field("System time (seconds)")),
            "rss_kb": int(field("Maximum resident set size (kbytes)")),
            "exit": int(field("Exit status"))}


def busy_jiffies(path):
    """Non-idle and total jiffies of the machine from a saved first line of /proc/stat."""
    v = [int(x) for x in open(path).read().split()[1:]]
    idle = v[3] + (v[4] if len(v) > 4 else 0)          # idle + iowait
    total = sum(v[:8])                                  # guest time is already in user
    return total - idle, total


def runs_of(run_dir, tool):
    out = []
    i = 1
    while os.path.exists(os.path.join(run_dir, f"{tool}.{i}.time")):
        r = parse_time_v(os.path.join(run_dir, f"{tool}.{i}.time"))
        s0, s1 = (os.path.join(run_dir, f"{tool}.{i}.stat{k}") for k in (0, 1))
        if os.path.exists(s0) and os.path.exists(s1):
            (b0, _), (b1, _) = busy_jiffies(s0), busy_jiffies(s1)
            hz = os.sysconf("SC_CLK_TCK")
            # CPU time the rest of the machine used while this run was timed.
            r["others_cpu_s"] = max(0.0, (b1 - b0) / hz - r["user"] - r["sys"])
        out.append(r)
        i += 1
    if not out:
        sys.exit(f"report.py: {run_dir}: no {tool}.1.time")
    bad = [r for r in out if r["exit"] != 0]
    if bad:
        sys.exit(f"report.py: a {tool} run exited with status {bad[0]['exit']}")
    return out


def summarize(runs, hexes):
    """hexes: one count per run (a multithreaded Gmsh run is not exactly reproducible)."""
    walls = [r["wall"] for r in runs]
    order = sorted(range(len(runs)), key=lambda i: runs[i]["wall"])
    pick_i = order[(len(runs) - 1) // 2]     # the median run (the lower one for an even count)
    pick = runs[pick_i]
    rss = max(r["rss_kb"] for r in runs) * 1024
    n = hexes[pick_i]
    return {"runs": len(runs), "median_run": pick_i + 1, "wall_s": pick["wall"], "cpu_s": pick["user"] + pick["sys"],
            "hexes": n, "hexes_per_s": n / pick["wall"], "hexes_per_s_cpu": n / (pick["user"] + pick["sys"]),
            "peak_rss_bytes": rss, "peak_rss_mib": rss / 2**20, "bytes_per_hex": rss / n,
            "walls_s": walls, "cpu_s_all": [r["user"] + r["sys"] for r in runs], "hexes_all": hexes,
            "rss_kb": [r["rss_kb"] for r in runs], "others_cpu_s": [r.get("others_cpu_s") for r in runs]}


def load(path):
    with open(path) as f:
        return json.load(f)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run_dir")
    ap.add_argument("out_md")
    ap.add_argument("--json")
    args = ap.parse_args()
    d = args.run_dir
    env = load(os.path.join(d, "env.json"))
    hstats = load(os.path.join(d, "hexmesh.stats.json"))
    hfile = load(os.path.join(d, "hexmesh.msh.json"))

    problems = []
    hruns = runs_of(d, "hexmesh")
    h = summarize(hruns, [hfile["hexes"]] * len(hruns))
    if hfile["hexes"] != hstats["hexes"]:
        problems.append(f"hexmesh: {hfile['hexes']} hexes in the .msh but {hstats['hexes']} in its stats")
    if abs(hfile["scaled_jacobian_min"] - hstats["scaled_jacobian"]["min"]) > 1e-9:
        problems.append(f"hexmesh: min scaled Jacobian {hfile['scaled_jacobian_min']} recomputed from the .msh, "
                        f"{hstats['scaled_jacobian']['min']} in its stats")
    h.update({"tool": "hexmesh", "version": env.get("hexmesh_version"), "msh_bytes": hfile["bytes"],
              "nodes": hfile["nodes"], "eps_t": hstats["eps_t"], "eps_g": hstats["eps_g"],
              "sj_min": hstats["scaled_jacobian"]["min"], "sj_mean": hstats["scaled_jacobian"]["mean"],
              "sj_below_0_5": hstats["scaled_jacobian"].get("below_0_5"),
              "stage_seconds": {s["stage"]: s["seconds"] for s in hstats.get("stage_seconds", [])},
              "elements_in_file": hfile["elements"]})
    if not h["hexes"] or set(hfile["elements"]) - {"hex8", "quad4"}:
        problems.append(f"hexmesh: elements in the .msh: {hfile['elements']}")

    # Gmsh variants: "gmsh" (the benchmark's, default 3D algorithm) and optional extras.
    gs = []
    for tool in ("gmsh", "gmsh-hxt"):
        if not os.path.exists(os.path.join(d, f"{tool}.1.time")):
            continue
        gruns = runs_of(d, tool)
        gres = [load(os.path.join(d, f"{tool}.result.{i + 1}.json")) for i in range(len(gruns))]
        gfile = load(os.path.join(d, f"{tool}.msh.json"))
        g = summarize(gruns, [r["hexes"] for r in gres])
        if gfile["hexes"] != gres[-1]["hexes"]:
            problems.append(f"{tool}: {gfile['hexes']} hexes in the last .msh but {gres[-1]['hexes']} in memory")
        if set(gfile["elements"]) - {"hex8", "quad4"}:
            problems.append(f"{tool}: not all-hex, elements in the .msh: {gfile['elements']}")
        mine = gres[g["median_run"] - 1]
        g.update({"tool": tool, "version": mine["version"], "threads": mine["threads"],
                  "algorithm3d": mine["algorithm3d"], "tet_factor": mine["tet_factor"],
                  "msh_bytes": gfile["bytes"], "nodes": gfile["nodes"],
                  "sj_min": gfile.get("scaled_jacobian_min"), "sj_below_0": gfile.get("scaled_jacobian_below_0"),
                  "steps_seconds": mine["steps_seconds"], "elements_in_file": gfile["elements"]})
        diff = g["hexes"] / h["hexes"] - 1
        if abs(diff) > 0.30:
            problems.append(f"{tool}: hex count {diff:+.0%} off hexmesh's (more than 30%): retune the size factor")
        g["ratio_wall"] = h["hexes_per_s"] / g["hexes_per_s"]
        g["ratio_cpu"] = h["hexes_per_s_cpu"] / g["hexes_per_s_cpu"]
        gs.append(g)
    g = gs[0] if gs and gs[0]["tool"] == "gmsh" else None

    def ok(flag):
        return "met" if flag else "NOT met"

    def elements(t):
        return ", ".join(f"{v:,} {k}" for k, v in t["elements_in_file"].items())

    def label(t):
        if t["tool"] == "hexmesh":
            return "hexmesh"
        if t["tool"] == "gmsh":
            return "gmsh"
        return "gmsh HXT (extra)" if t["algorithm3d"] == 10 else f"gmsh Algorithm3D={t['algorithm3d']} (extra)"

    tools = [h] + gs
    head = ("tool", "version", "hexes", "wall s", "hexes/s", "CPU s", "peak RSS MiB", "bytes/hex", ".msh MB")
    rows = [head]
    for t in tools:
        rows.append((label(t), t["version"].replace("hexmesh ", ""), f"{t['hexes']:,}", f"{t['wall_s']:.2f}",
                     f"{t['hexes_per_s']:,.0f}", f"{t['cpu_s']:.2f}", f"{t['peak_rss_mib']:.1f}",
                     f"{t['bytes_per_hex']:.0f}", f"{t['msh_bytes'] / 1e6:.1f}"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
    table_txt = "\n".join("  ".join(c.rjust(w) if i > 1 else c.ljust(w) for i, (c, w) in enumerate(zip(r, widths)))
                          for r in rows)
    md_rows = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * 2 + ["---:"] * (len(head) - 2)) + "|"]
    md_rows += ["| " + " | ".join(r) + " |" for r in rows[1:]]

    summary = []
    if g:
        summary.append(f"**hexmesh rate / gmsh rate: {g['ratio_wall']:.1f}x** (wall time; target >= "
                       f"{RATE_TARGET:.0f}x: {ok(g['ratio_wall'] >= RATE_TARGET)}); by CPU time "
                       f"{g['ratio_cpu']:.1f}x")
    for x in gs[1:] if g else gs:
        summary.append(f"hexmesh rate / {label(x)} rate: {x['ratio_wall']:.1f}x (wall), {x['ratio_cpu']:.1f}x (CPU)")
    summary.append(f"**hexmesh peak memory: {h['bytes_per_hex']:.0f} bytes/hex** "
                   f"(target <= {BYTES_PER_HEX_TARGET:.0f}: {ok(h['bytes_per_hex'] <= BYTES_PER_HEX_TARGET)})")
    summary.append(f"hexmesh quality (its stats): eps_t {h['eps_t']:.4f}, eps_g {h['eps_g']:.4f}, "
                   f"scaled Jacobian min {h['sj_min']:.4f} mean {h['sj_mean']:.4f}")
    for x in gs:
        summary.append(f"{label(x)} quality: scaled Jacobian min {x['sj_min']:.4f} "
                       f"({x['sj_below_0']} hexes <= 0), recomputed from its .msh by bench/msh_stats.py")
    others = []
    for t in tools:
        if all(x is not None for x in t["others_cpu_s"]):
            share = max(x / (w * env["nproc"]) for x, w in zip(t["others_cpu_s"], t["walls_s"]))
            others.append((label(t), sum(t["others_cpu_s"]), sum(t["walls_s"]), share))
    busy = any(share > 0.10 for *_, share in others)
    if others:
        summary.append("other processes used " + "; ".join(
            f"{cpu:.1f} CPU-s during the {w:.0f} s of {name} runs (at most {share:.0%} of the machine)"
            for name, cpu, w, share in others)
            + (": **the machine was busy, wall times are inflated** (compare CPU s)" if busy else ""))
    summary.append(f"load average before / after: {env['load_before']} / {env.get('load_after', '?')}")
    print("\n".join([table_txt, ""] + [x.replace("**", "") for x in summary]
                    + [f"PROBLEM: {p}" for p in problems]))

    md = [f"# hexmesh benchmark: {env['date']}", "",
          f"Written by `bench/run.sh`: {env['runs']} timed run(s) of each tool, interleaved; each row is "
          "the run with the median wall time. See [../README.md](../README.md) for what is measured and how.",
          "", "## Machine", "",
          f"- CPU: {env['cpu']}, {env['nproc']} logical CPUs ({env['virt']})",
          f"- memory: {env['mem_gib']:.1f} GiB; OS: Debian {env['debian']}, kernel {env['kernel']}",
          f"- hexmesh: {env['hexmesh_version']}, commit {env['commit']}, binary {env.get('binary', '?')}, "
          f"build type {env['build_type']}, compiler {env['compiler']}",
          f"- gmsh: {g['version'] if g else 'not run'} (Debian python3-gmsh, Python API), General.NumThreads = "
          f"{g['threads'] if g else '-'}, Mesh.Algorithm3D default (1, Delaunay), Mesh.SubdivisionAlgorithm = 2",
          f"- load average before / after the run: {env['load_before']} / {env.get('load_after', '?')}"
          + (" (**the machine was busy: other processes competed for the CPUs, wall times are "
             "inflated; the CPU column is less affected**)" if busy else ""),
          "", "## Model", "",
          f"`{env['model']}`: {env['model_summary']}", "",
          "## Results", ""] + md_rows + [""] + [f"- {x}" for x in summary] + [""]
    md += ["Columns: *wall s* = elapsed time of the whole process (start to exit, mesh file written), "
           "from `/usr/bin/time -v`; *hexes/s* = hexes / wall s; *CPU s* = user + system time; "
           "*peak RSS* = maximum resident set size (MiB = 2^20 bytes), the largest of the runs; "
           "*bytes/hex* = peak RSS bytes / hexes; *.msh MB* = file size (10^6 bytes), MSH 4.1 ASCII. "
           "hexmesh's hexes are counted from its .msh ($Elements, type 5) and checked against its stats; "
           "gmsh's per run from the model in memory, checked against the last run's .msh.", ""]
    md += ["## Details", "",
           "- hexmesh stages (s, its stats, last run): "
           + ", ".join(f"{k} {v:.3f}" for k, v in h["stage_seconds"].items()),
           f"- hexmesh .msh (same every run): {h['nodes']:,} nodes; {elements(h)}; "
           f"{h['sj_below_0_5']:,} hexes with scaled Jacobian < 0.5"]
    for t in tools:
        md.append(f"- {label(t)}: wall (s) {', '.join(f'{w:.2f}' for w in t['walls_s'])}; CPU (s) "
                  f"{', '.join(f'{c:.2f}' for c in t['cpu_s_all'])}; peak RSS (kB) {', '.join(map(str, t['rss_kb']))}"
                  + (f"; hexes {', '.join(f'{n:,}' for n in t['hexes_all'])}" if t is not h else ""))
    for x in gs:
        md += [f"- {label(x)} steps timed inside the process (s, median run): "
               + ", ".join(f"{k} {v:.2f}" for k, v in x["steps_seconds"].items()),
               f"- {label(x)} .msh (last run): {x['nodes']:,} nodes; {elements(x)}; size field = "
               f"{x['tet_factor']:g} x hexmesh's edge lengths (each tet is split into 4 hexes, halving edges)"]
    if problems:
        md += ["", "## Problems", ""] + [f"- {p}" for p in problems]
    tmp = args.out_md + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(md) + "\n")
    os.replace(tmp, args.out_md)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"env": env, "tools": tools, "problems": problems}, f, indent=1)
            f.write("\n")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
