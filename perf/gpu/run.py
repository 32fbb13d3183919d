#!/usr/bin/env python3
"""bagnold on the GPU machine: one prepared script, about 8 minutes, from binaries built beforehand.

Made here by perf/gpu/pack.sh (gpu-bundle/bundle.tar.xz: the CUDA build, its shared libraries, the
CPU runs to compare with); run there by perf/gpu/run.sh, which unpacks it and calls this script. In order, each step with its own time limit, so that a
failing or slow step leaves the others their time:

 1. device: nvidia-smi's card, memory, driver and clocks; Kokkos's view of the device.
 2. bandwidth: perf/device_bandwidth (copy, triad, read over 1 GiB arrays) on the device.
 3. correctness: the LammpsBenchmark tests on the device backend (LAMMPS's benchmark within its
    targets or the chaos floor; the device against the Serial run after 1000 steps, within a few
    times the chaos floor), then the rest of the device suite as far as its time allows; and
    `bagnold compare` of a device run of the benchmark with LAMMPS and with the CPU run made here.
 4. throughput: the benchmark (32 000 grains) and its copies tiled 2 x 4 (256 000) and 4 x 8
    (1 024 000) in x and y, then the H = 100 pile of 1 000 000 grains on a 100 x 100 base
    (perf/gpu/pile-H100.toml), which first collapses from its lattice for up to --settle seconds and
    is then timed over --pile-steps steps after a restart. Whole runs, neighbor rebuilds included,
    stress sampling off; each with the floor: bytes per grain-step over the measured bandwidth.

Writes gpu.md (the table), gpu.json (everything) and gpu.log (every command and its output) into
--out ($OUT on the GPU machine, else perf/results/gpu/).

--backend openmp --quick runs the same steps at small sizes on a CPU build (bin/ref folders given
with --bin and --ref): the check that this script works before GPU time is spent on it.
"""
import argparse
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "perf"))
from tiling import tile_xy  # noqa: E402

TARGET_RATE = 1e9        # atom-steps/s, the H = 100 pile (issue "GPU")
TARGET_FLOOR_RATIO = 0.5  # within 2x of the bandwidth floor


class Runner:
    def __init__(self, log_path, deadline, env):
        self.log = open(log_path, "w")
        self.deadline = deadline
        self.env = env

    def left(self):
        return self.deadline - time.time()

    def __call__(self, cmd, limit, cwd=None):
        """Runs cmd for at most `limit` seconds (and never past the deadline): (rc, output)."""
        limit = max(1.0, min(limit, self.left()))
        start = time.time()
        self.log.write("\n$ %s   (limit %.0f s)\n" % (" ".join(cmd), limit))
        self.log.flush()
        try:
            p = subprocess.run(cmd, cwd=cwd, env=self.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True, timeout=limit)
            rc, out = p.returncode, p.stdout
        except subprocess.TimeoutExpired as e:
            rc, out = 124, (e.stdout or b"").decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
            out += "\n[timed out after %.0f s]\n" % limit
        except OSError as e:
            rc, out = 127, str(e)
        self.log.write(out)
        self.log.write("[rc %d, %.1f s]\n" % (rc, time.time() - start))
        self.log.flush()
        print("  %s: rc %d in %.1f s" % (os.path.basename(cmd[0]) + " " + " ".join(cmd[1:3]), rc, time.time() - start),
              flush=True)
        return rc, out


def summary(path):
    values = {}
    if os.path.exists(path):
        for line in open(path):
            k, _, v = line.partition(": ")
            values[k] = v.strip()
    return values


def floor_bytes(s):
    """Bytes a grain-step must move with a full list (perf/README.md, "The GPU floor"): each array
    read or written once per phase, the partner data of a row assumed found in cache."""
    grains = float(s["grains"])
    slots = float(s["neighbor_slots_per_grain"])
    contacts = 2.0 * float(s["final_contacts"]) / grains  # full list: each contact in both rows
    ghosts = float(s.get("ghosts_local", 0)) / grains
    kick = 2 * (4 * 24 + 8 + 8 + 1 + 2 * 24)        # read v, w, F, T, m, R, frozen; write v, w
    drift = 24 + 24 + 1 + 24 + 24                    # read x, v, frozen, x at build; write x
    force = 3 * 24 + 8 + 8 + 1 + slots * 5 + contacts * (24 + 24 + 1) + 2 * 24  # own data, slots, u_t, F and T
    ghost = ghosts * 2 * 72                          # 9 doubles read and written per periodic image
    return kick + drift + force + ghost


def parse_gtest(out):
    passed = re.findall(r"^\[       OK \] (\S+)", out, re.M)
    failed = sorted(set(re.findall(r"^\[  FAILED  \] (\S+?)(?:,| \(|$)", out, re.M)))
    skipped = re.findall(r"^\[  SKIPPED \] (\S+)", out, re.M)
    started = re.findall(r"^\[ RUN      \] (\S+)", out, re.M)
    unfinished = [t for t in started if t not in passed and t not in failed and t not in skipped]
    return {"passed": len(passed), "failed": failed, "skipped": len(skipped), "unfinished": unfinished}


def parse_compare(out):
    m = re.search(r"positions at step (\d+): (\d+) atoms compared, (\d+) unmatched, RMS difference ([0-9.eE+-]+) d, "
                  r"max ([0-9.eE+-]+) d", out)
    energies = {}
    for step, what, rel in re.findall(r"^(\d+)\s+(\S+)\s+\S+\s+\S+\s+([0-9.eE+-]+)\s*$", out, re.M):
        energies["%s@%s" % (what, step)] = float(rel)
    if not m:
        return {"energies": energies}
    return {"step": int(m.group(1)), "compared": int(m.group(2)), "unmatched": int(m.group(3)),
            "rms_position": float(m.group(4)), "max_position": float(m.group(5)), "energies": energies}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bundle", default=os.path.join(ROOT, "build-cuda", "bundle"),
                    help="what perf/gpu/pack.sh staged (run.sh passes its unpacked copy)")
    ap.add_argument("--bin", help="folder of bagnold, bagnold_tests, device_bandwidth (default: BUNDLE/bin)")
    ap.add_argument("--ref", help="the CPU runs cpu/ and cpu-jitter/ (default: BUNDLE/ref)")
    ap.add_argument("--out", default=os.environ.get("OUT") or os.path.join(ROOT, "perf", "results", "gpu"))
    ap.add_argument("--backend", default="cuda", choices=["cuda", "openmp"])
    ap.add_argument("--budget", type=float, default=510, help="seconds for the whole script")
    ap.add_argument("--settle", type=float, default=120, help="most seconds of pile collapse before the timed run")
    ap.add_argument("--pile-steps", type=int, default=2000, help="timed steps of the H = 100 pile")
    ap.add_argument("--quick", action="store_true", help="small sizes: a check of this script on a CPU build")
    args = ap.parse_args()
    bindir = args.bin or os.path.join(args.bundle, "bin")
    refdir = args.ref or os.path.join(args.bundle, "ref")
    space = {"cuda": "Cuda", "openmp": "OpenMP"}[args.backend]
    os.makedirs(args.out, exist_ok=True)
    work = os.path.join("/tmp", "bagnold-gpu-%d" % os.getpid())
    os.makedirs(work, exist_ok=True)
    start = time.time()

    # The binaries carry sm_80 code and compute_80 PTX: on an sm_90 card the driver compiles the
    # PTX at the first launch of each kernel, once per machine if its cache is large enough.
    env = dict(os.environ, OMP_PROC_BIND="false", CUDA_CACHE_MAXSIZE=str(4 << 30))
    lib = os.path.join(args.bundle, "lib")
    if os.path.isdir(lib):
        env["LD_LIBRARY_PATH"] = lib + (":" + env["LD_LIBRARY_PATH"] if env.get("LD_LIBRARY_PATH") else "")
    manifest = {}
    if os.path.exists(os.path.join(args.bundle, "MANIFEST")):
        manifest = summary(os.path.join(args.bundle, "MANIFEST"))
        # The binaries read the tests' data and the default scene under the folder they were built
        # in; on another machine that folder is this repository copy.
        src = manifest.get("source_dir", "")
        if src and not os.path.exists(src) and os.path.realpath(src) != ROOT:
            try:
                os.makedirs(os.path.dirname(src), exist_ok=True)
                os.symlink(ROOT, src)
            except OSError as e:
                print("cannot link %s to %s: %s (the tests will not find their data)" % (src, ROOT, e))
    run = Runner(os.path.join(args.out, "gpu.log"), start + args.budget, env)
    exe = lambda name: os.path.join(bindir, name)  # noqa: E731
    result = {"date": time.strftime("%Y-%m-%d", time.gmtime()), "backend": space, "bundle": manifest,
              "host": {"cpu": next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo")
                                     if l.startswith("model name")), platform.processor()),
                       "cores": os.cpu_count(), "platform": platform.platform()}}

    # ---- 1. device
    print("1. device", flush=True)
    device = {}
    if shutil.which("nvidia-smi"):
        rc, out = run(["nvidia-smi", "--query-gpu=name,memory.total,driver_version,clocks.max.sm,clocks.max.memory,"
                       "pcie.link.gen.max", "--format=csv,noheader"], 30)
        if rc == 0 and out.strip():
            keys = ["name", "memory", "driver", "max_sm_clock", "max_memory_clock", "pcie_gen"]
            device = dict(zip(keys, [v.strip() for v in out.strip().splitlines()[0].split(",")]))
    rc, out = run([exe("device_bandwidth"), "--config", "--doubles", "1000", "--repeat", "1"], 60)
    device["kokkos"] = [l.strip() for l in out.splitlines() if re.search(r"KOKKOS_ENABLE_CUDA|Device|Cuda|compute|arch",
                                                                         l, re.I)][:12]
    result["device"] = device

    # ---- 2. bandwidth
    print("2. bandwidth", flush=True)
    doubles = str(1 << 24) if args.quick else str(1 << 27)
    rc, out = run([exe("device_bandwidth"), "--doubles", doubles, "--repeat", "20"], 60)
    bandwidth = json.loads(out.strip().splitlines()[-1]) if rc == 0 else {}
    result["bandwidth"] = bandwidth
    triad = bandwidth.get("triad_GBps", float("nan")) * 1e9

    # ---- 3. correctness
    print("3. correctness", flush=True)
    tests = {}
    rc, out = run([exe("bagnold_tests"), "--gtest_filter=LammpsBenchmark/%s.*" % space], 150)
    tests["lammps_benchmark"] = dict(parse_gtest(out), rc=rc,
                                     lines=[l.strip() for l in out.splitlines() if re.search(r"chaos floor|max position", l)])
    rest = 60 if args.quick else 150
    rc, out = run([exe("bagnold_tests"), "--gtest_filter=*/%s.*:-LammpsBenchmark/*" % space], rest)
    tests["device_suite"] = dict(parse_gtest(out), rc=rc)
    result["tests"] = tests

    bench = os.path.join(ROOT, "inputs", "lammps-bench-chute.toml")
    dev_run = os.path.join(work, "bench-1000")
    rc, out = run([exe("bagnold"), "run", bench, "--backend", args.backend, "--out", dev_run, "--no-progress",
                   "--set", "run.neighbor_list=full"], 90)
    compare = {}
    if rc == 0:
        for name, extra in (("vs_lammps", []), ("vs_cpu", ["--against", os.path.join(refdir, "cpu")])):
            rc, out = run([exe("bagnold"), "compare", dev_run] + extra, 30)
            compare[name] = dict(parse_compare(out), rc=rc)
    rc, out = run([exe("bagnold"), "compare", os.path.join(refdir, "cpu"), "--against", os.path.join(refdir, "cpu-jitter")], 30)
    compare["chaos_floor"] = dict(parse_compare(out), rc=rc)
    result["compare"] = compare

    # ---- 4. throughput
    print("4. throughput", flush=True)
    cases = [("chute-1x1", 1, 1, 2000), ("chute-2x4", 2, 4, 1000), ("chute-4x8", 4, 8, 500)]
    if args.quick:
        cases = [("chute-1x1", 1, 1, 200), ("chute-2x1", 2, 1, 100)]
    rows = []

    def timed(name, cmd, limit):
        rc, out = run(cmd, limit)
        s = summary(os.path.join(cmd[cmd.index("--out") + 1], "summary.txt"))
        row = {"case": name, "rc": rc}
        if rc == 0 and s:
            row.update({k: s.get(k) for k in ("grains", "steps", "wall_seconds", "atom_steps_per_second",
                                              "neighbor_builds", "neighbor_list", "neighbor_slots_per_grain",
                                              "memory_bytes_per_grain", "final_contacts", "ghosts_local",
                                              "host_device_copies", "host_device_bytes")})
            row["phases"] = {k[len("seconds_"):]: float(v) for k, v in s.items() if k.startswith("seconds_") and float(v) > 0}
            row["floor_bytes_per_grain_step"] = floor_bytes(s)
            row["floor_atom_steps_per_second"] = triad / row["floor_bytes_per_grain_step"]
            row["of_floor"] = float(s["atom_steps_per_second"]) / row["floor_atom_steps_per_second"]
        rows.append(row)
        return row

    for name, nx, ny, steps in cases:
        data = os.path.join(work, "%s.data" % name)
        tile_xy(os.path.join(ROOT, "inputs", "data", "data.chute.gz"), data, nx, ny)
        timed(name, [exe("bagnold"), "run", bench, "--backend", args.backend, "--steps", str(steps),
                     "--thermo-every", str(steps), "--out", os.path.join(work, name), "--no-progress",
                     "--set", 'particles.lammps_data="%s"' % data, "--set", "output.dump_final=false"], 120)
        os.remove(data)

    pile = os.path.join(HERE, "pile-H100.toml")
    sets = ["--set", "pile.length=20", "--set", "pile.width=20", "--set", "pile.height=20"] if args.quick else []
    grains = 8000 if args.quick else 1000000
    rate = max([float(r["atom_steps_per_second"]) for r in rows if r.get("atom_steps_per_second")] or [1e7])
    settle_steps = int(max(1000, min(100000, rate * args.settle / grains)) // 1000 * 1000)
    settle_dir = os.path.join(work, "pile-settle")
    row = timed("pile-H100-collapse", [exe("bagnold"), "run", pile, "--backend", args.backend, "--steps", str(settle_steps),
                                       "--out", settle_dir, "--no-progress"] + sets, args.settle + 120)
    if row["rc"] == 0:
        timed("pile-H100", [exe("bagnold"), "run", pile, "--backend", args.backend, "--restart", settle_dir,
                            "--steps", str(settle_steps + args.pile_steps), "--out", os.path.join(work, "pile-timed"),
                            "--no-progress"] + sets, 120)
    result["throughput"] = rows
    result["seconds"] = time.time() - start
    write(args, result)
    shutil.rmtree(work, ignore_errors=True)


def fmt(v, spec="%.3g"):
    try:
        return spec % float(v)
    except (TypeError, ValueError):
        return "—"


def write(args, r):
    with open(os.path.join(args.out, "gpu.json"), "w") as f:
        json.dump(r, f, indent=1)
    d, b = r.get("device", {}), r.get("bandwidth", {})
    t = ["# bagnold on %s (%s)\n" % (d.get("name", r["backend"]), r["date"])]
    t.append("device: %s; memory %s; driver %s; max clocks SM %s, memory %s. Host: %d cores, %s." %
             (d.get("name", "—"), d.get("memory", "—"), d.get("driver", "—"), d.get("max_sm_clock", "—"),
              d.get("max_memory_clock", "—"), r["host"]["cores"], r["host"]["cpu"]))
    t.append("build: %s, commit %s, %s\n" % (r["bundle"].get("nvcc", "—"), r["bundle"].get("commit", "—"),
                                             r["bundle"].get("kokkos_arch", "")))
    t.append("bandwidth (%s, %s doubles, best of %s): copy %s GB/s, triad %s GB/s, read %s GB/s\n" %
             (b.get("space", "—"), b.get("doubles", "—"), b.get("repeat", "—"), fmt(b.get("copy_GBps"), "%.0f"),
              fmt(b.get("triad_GBps"), "%.0f"), fmt(b.get("read_GBps"), "%.0f")))
    t.append("## Correctness\n")
    for name, x in r.get("tests", {}).items():
        t.append("- tests %s: %d passed, %d failed %s, %d skipped, %d not finished in time (rc %d)" %
                 (name, x["passed"], len(x["failed"]), x["failed"] or "", x["skipped"], len(x["unfinished"]), x["rc"]))
        for line in x.get("lines", []):
            t.append("  - %s" % line)
    c = r.get("compare", {})
    for name, what in (("vs_lammps", "device run vs LAMMPS's log and dump"),
                       ("vs_cpu", "device run vs the CPU run (OpenMP, full list)"),
                       ("chaos_floor", "chaos floor: CPU run vs CPU run with positions shifted by 1e-13 d")):
        x = c.get(name, {})
        t.append("- %s, step 1000: RMS position difference %s d, max %s d; energies %s" %
                 (what, fmt(x.get("rms_position")), fmt(x.get("max_position")),
                  ", ".join("%s %s" % (k, fmt(v)) for k, v in sorted(x.get("energies", {}).items())) or "—"))
    t.append("\n## Throughput (whole runs, neighbor rebuilds included, stress sampling off)\n")
    t.append("| case | grains | steps | atom-steps/s | of floor | floor B/grain-step | list slots/grain | rebuilds | B/grain | host-device copies | phases (s) |")
    t.append("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for x in r.get("throughput", []):
        if x.get("atom_steps_per_second") is None:
            t.append("| %s | failed (rc %d, see gpu.log) | | | | | | | | | |" % (x["case"], x["rc"]))
            continue
        t.append("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
            x["case"], x["grains"], x["steps"], fmt(x["atom_steps_per_second"]), fmt(x["of_floor"], "%.2f"),
            fmt(x["floor_bytes_per_grain_step"], "%.0f"), fmt(x["neighbor_slots_per_grain"], "%.2f"),
            x["neighbor_builds"], fmt(x["memory_bytes_per_grain"], "%.0f"), x.get("host_device_copies") or "—",
            ", ".join("%s %.2f" % kv for kv in x["phases"].items())))
    pile = next((x for x in r.get("throughput", []) if x["case"] == "pile-H100" and x.get("atom_steps_per_second")), None)
    t.append("\ntargets: H = 100 pile >= %.0e atom-steps/s: %s; within 2x of the floor: %s" % (
        TARGET_RATE, fmt(pile and pile["atom_steps_per_second"]), fmt(pile and pile["of_floor"], "%.2f")))
    t.append("\n(%.0f s in all; commands and output in gpu.log)" % r["seconds"])
    open(os.path.join(args.out, "gpu.md"), "w").write("\n".join(t) + "\n")
    print("\n".join(t))


if __name__ == "__main__":
    main()
