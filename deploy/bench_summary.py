#!/usr/bin/env python3
"""The table of ./deploy/bench.sh from the files of one bench run (its output directory).

Every row comes from a measurement of that run: the core's Google Benchmark JSON, the ping-pong
and the machine floor's printed lines, the reports, stderr and memory samples of `rfdi run`.
Usage: bench_summary.py OUT_DIR COMMIT
"""
import json
import os
import re
import sys

out, commit = sys.argv[1], sys.argv[2]


def path(name):
    return os.path.join(out, name)


def core(name):
    for b in json.load(open(path("core.json")))["benchmarks"]:
        if b["name"] == name:
            return b
    raise SystemExit(f"bench_summary: {name} missing from core.json")


def ns_per_item(b):
    return 1e9 / b["items_per_second"]


def cpu_ns(b):
    scale = {"ns": 1, "us": 1e3, "ms": 1e6, "s": 1e9}[b["time_unit"]]
    return b["cpu_time"] * scale


def round_trip(name):
    words = open(path(name)).read().split()
    return float(words[words.index("p50") + 1]), float(words[words.index("p99") + 1])


def floor(name):
    for line in open(path(name)):
        m = re.search(r"(\d+) wake-ups: late p50 ([\d.]+) us p99 ([\d.]+) us max ([\d.]+) us; later than 1 ms: (\d+)", line)
        if m:
            return {"n": int(m[1]), "p50": float(m[2]), "p99": float(m[3]), "max": float(m[4]), "late": int(m[5])}
    raise SystemExit(f"bench_summary: no sleeping-loop line in {name}")


def scheduling(name):
    for line in open(path(name)):
        if line.startswith("scheduling:"):
            return line.split(":", 1)[1].strip()
    return "?"


def per_service(errfile, label):
    for line in open(path(errfile)):
        if label in line:
            v = line.split(label)[1].split()
            return {n: float(x) for n, x in zip(v[0::2], v[1::2])}
    raise SystemExit(f"bench_summary: no '{label}' line in {errfile}")


def memory(name):
    rows = {}
    for line in open(path(name + ".memory")):
        n, rss, pss = line.split()
        rows[n] = (int(rss) / 1024, int(pss) / 1024)
    return rows


def report(name):
    return json.load(open(path(name + ".json")))


rows = []


def row(measure, now, target, met):
    rows.append((measure, now, target, "met" if met is True else ("missed" if met is False else "")))


rt = report("realtime")
rt_other = report("realtime_other")
lk = report("lockstep")
fl = floor("floor.txt")
fl_normal = floor("floor_normal.txt")
misses = rt["timing"]["deadline_misses"]
steps = rt["steps"]
per = rt["timing"]["step_period_us"]
row(f"realtime 1 kHz, {steps // 1000} s: deadline misses",
    f"{misses:,} ({100.0 * misses / steps:.2f} %)",
    f"<= 2 x the SCHED_FIFO floor ({2 * fl['late']:,})", misses <= 2 * fl["late"])
row("realtime step period p99 / max", f"{per['p99']:,.0f} / {per['max']:,.0f} us", "p99 <= 1,100 us", per["p99"] <= 1100)
row(f"machine floor, sleeping 1 kHz loop, {scheduling('floor.txt')}: > 1 ms late",
    f"{fl['late']:,} of {fl['n']:,}, p50 late {fl['p50']:.0f} us", "(reference)", None)
row("machine floor, the same loop in the normal class: > 1 ms late",
    f"{fl_normal['late']:,} of {fl_normal['n']:,}, p50 late {fl_normal['p50']:.0f} us", "(reference)", None)
om = rt_other["timing"]["deadline_misses"]
row("whole system in the normal class (realtime.policy=other), same run",
    f"{om:,} misses ({100.0 * om / rt_other['steps']:.2f} %) against {misses:,} at SCHED_FIFO",
    "(what the lever gives)", None)
cpu_rt = sum(per_service("realtime.err", "CPU time (s):").values()) * 1e6 / steps
cpu_lk = sum(per_service("lockstep.err", "CPU time (s):").values()) * 1e6 / lk["steps"]
row("services' CPU per step, realtime / lockstep", f"{cpu_rt:,.0f} / {cpu_lk:,.0f} us", "<= 500 / <= 400 us",
    cpu_rt <= 500 and cpu_lk <= 400)
rt_p50, _ = round_trip("pingpong.txt")
li_p50, _ = round_trip("pingpong_listener.txt")
lp50 = lk["timing"]["step_period_us"]["p50"]
row("lockstep step period p50 (x bare ping-pong through a wait set; x in the receive thread)",
    f"{lp50:,.0f} us ({lp50 / rt_p50:.1f} x; {lp50 / li_p50:.1f} x)", "<= 1.5 x", lp50 / rt_p50 <= 1.5)
ff = core("BM_FullStep_FaultFree")["items_per_second"]
sat = core("BM_FullStep_PaperSaturated")["items_per_second"]
row("in-process full step, fault-free / saturated scenario", f"{ff / 1e3:,.0f}k / {sat / 1e3:,.0f}k steps/s",
    ">= 1,000k / >= 750k", ff >= 1e6 and sat >= 7.5e5)
plant = cpu_ns(core("BM_Plant")) / 1e3
row("plant step (its integrator's sub-steps)", f"{plant:.2f} us", "<= 0.8 us", plant <= 0.8)
cls = ns_per_item(core("BM_ClassifierPerStep"))
row("classifier per step, amortised (add + evaluate every 50 steps)", f"{cls / 1e3:.2f} us", "<= 0.2 us",
    cls <= 200)
peak = per_service("realtime.err", "peak RSS (MiB):")
mem = memory("realtime")
row("RSS per service (peak, realtime)", f"{min(peak.values()):.0f}-{max(peak.values()):.0f} MB", "<= 20 MB",
    max(peak.values()) <= 20)
if mem:
    row("PSS per service (half-way through the realtime run: shared pages divided)",
        f"{min(p for _, p in mem.values()):.0f}-{max(p for _, p in mem.values()):.0f} MB", "(what each adds)", None)

print()
print(f"== the table (commit {commit}; {os.cpu_count()} CPUs)")
print("| measure | now | target | |")
print("|---|---|---|---|")
for r in rows:
    print("| " + " | ".join(r) + " |")
print()
print("per service, realtime: CPU us/step " + ", ".join(
    f"{n} {v * 1e6 / steps:.0f}" for n, v in per_service("realtime.err", "CPU time (s):").items()))
print("per service, lockstep: CPU us/step " + ", ".join(
    f"{n} {v * 1e6 / lk['steps']:.0f}" for n, v in per_service("lockstep.err", "CPU time (s):").items()))
print("per service, realtime: peak RSS / PSS MB " + ", ".join(
    f"{n} {peak.get(n, 0):.0f}/{mem[n][1]:.0f}" if n in mem else f"{n} {peak.get(n, 0):.0f}/-" for n in peak))
