"""The export's figures (RESULTS.md, section "Export to a flight computer"): for every exported
policy, the ONNX file's size, the C code's flash and RAM, the C `step`'s time on one core of this
machine, the FLOPs per step with a Cortex-M4 estimate, and the agreement with the Python policy
over the software-in-the-loop episodes (those of tests/test_export.py).

    python training/experiments/export_costs.py --out results/experiments/export

Writes `costs.json` and `costs.md` (the table). Time the C only on a quiet machine: nothing else
compiling or training (the script says what ran beside it: nothing of its own, one process).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import gymnasium as gym
import numpy as np

import propfail  # noqa: F401
from propfail.envs.scenario import SCENARIOS
from propfail.export import export, load_target
from propfail.export.runtime import C_FLAGS, compiler
from propfail.training.software_in_the_loop import compare

EPISODES, SEED = 20, 9100
#: The Cortex-M4 estimate: 168 MHz, a sustained 0.3 FLOP per cycle (a single-precision
#: multiply-accumulate, 3 cycles, and its two 2-cycle loads per 2 FLOPs, in the Cortex-M4 TRM's FPU
#: timings; division and square root 14 cycles), i.e. about 50 MFLOPS. An estimate, not a measurement.
M4_MFLOPS = 50.0
CONTROL_PERIOD_MS = 10.0

BENCH_C = r"""
#define _POSIX_C_SOURCE 199309L
#include "policy.h"
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

int main(int argc, char **argv)
{
    FILE *f = fopen(argv[1], "rb");
    long n, i, r, k;
    float *obs, a[PROPFAIL_POLICY_ACTION_SIZE];
    volatile float sink = 0.0f;
    propfail_policy_state s;
    long reps = atol(argv[2]);
    if (!f) return 2;
    fseek(f, 0, SEEK_END);
    n = ftell(f) / (long)(sizeof(float) * PROPFAIL_POLICY_OBS_SIZE);
    rewind(f);
    obs = malloc(sizeof(float) * PROPFAIL_POLICY_OBS_SIZE * n);
    if (fread(obs, sizeof(float), PROPFAIL_POLICY_OBS_SIZE * n, f) != (size_t)(PROPFAIL_POLICY_OBS_SIZE * n)) return 3;
    fclose(f);
    for (k = 0; k < 7; ++k) {
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (r = 0; r < reps; ++r) {
            propfail_policy_init(&s);
            for (i = 0; i < n; ++i) {
                propfail_policy_step(&s, obs + PROPFAIL_POLICY_OBS_SIZE * i, a);
                sink += a[0];
            }
        }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        printf("%.3f\n", ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / (double)(reps * n));
    }
    return 0;
}
"""

TARGETS = ([(f"propfail/{p.name}", None) for p in sorted((Path(propfail.__file__).parent / "policies" / "shipped").iterdir())
            if (p / "config.yml").is_file()]
           + [(f"propfail/{t}-v0", "lqr") for t in ("LoseOne", "LoseTwo", "LoseThree")]
           + [("propfail/MidFlightAny-v0", "recovery"), ("propfail/LoseOne-v0", "recovery")])


def observations(env_id: str, reference, steps: int = 500) -> np.ndarray:
    """The first `steps` observations of one episode flown by the Python policy (the C is timed on them)."""
    sc = next(s for s in SCENARIOS if s.env_id == env_id)
    env = gym.make(sc.env_id, **sc.env_kwargs)
    obs, _ = env.reset(seed=SEED)
    out = []
    for k in range(steps):
        out.append(obs)
        a, _ = reference.predict(obs[None, :].astype(np.float32), episode_start=np.array([k == 0]))
        obs, _, term, trunc, _ = env.step(a[0])
        if term or trunc:
            break
    return np.asarray(out, dtype=np.float32)


def c_costs(folder: Path, obs: np.ndarray, work: Path) -> dict:
    cc = compiler()
    obj = work / "policy.o"
    subprocess.run([cc, *C_FLAGS, "-O2", "-fstack-usage", "-c", str(folder / "policy.c"), "-I", str(folder), "-o", str(obj)],
                   check=True, cwd=work)
    sections = {}
    for line in subprocess.run(["size", "-A", str(obj)], capture_output=True, text=True, check=True).stdout.splitlines()[2:]:
        parts = line.split()
        if len(parts) >= 2 and parts[1].isdigit():
            sections[parts[0]] = int(parts[1])
    flash = sum(v for k, v in sections.items() if k.startswith((".text", ".rodata", ".data")))
    ram_static = sum(v for k, v in sections.items() if k.startswith((".data", ".bss")))
    stack = 0
    for line in (work / "policy.su").read_text().splitlines():
        name, size = line.split("\t")[0], line.split("\t")[1]
        if name.endswith("propfail_policy_step"):
            stack = int(size)
    (work / "bench.c").write_text(BENCH_C)
    obs_file = work / "obs.bin"
    obs.astype(np.float32).tofile(obs_file)
    exe = work / "bench"
    subprocess.run([cc, "-std=c99", "-O2", "-I", str(folder), str(work / "bench.c"), str(folder / "policy.c"), "-o", str(exe), "-lm"],
                   check=True)
    reps = max(1, int(2e5 / len(obs)))
    times = [float(x) for x in subprocess.run([str(exe), str(obs_file), str(reps)], capture_output=True, text=True,
                                              check=True).stdout.split()]
    info = json.loads((folder / "export.json").read_text())
    return {"flash_bytes": flash, "ram_bytes": ram_static + 4 * max(info["state_size"], 1) + stack, "stack_bytes": stack,
            "ns_per_step": float(np.median(times)), "ns_per_step_runs": times, "compiler": cc}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/experiments/export")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for env_id, kind in TARGETS:
            name = f"{env_id.split('/')[1]} ({kind or 'learned'})"
            folder = export(env_id, Path(tmp) / name.replace(" ", "_").replace("(", "").replace(")", ""), kind=kind).out
            info = json.loads((folder / "export.json").read_text())
            reference = lambda: load_target(env_id, kind)[0]  # noqa: E731
            work = Path(tmp) / ("work_" + folder.name)
            work.mkdir()
            cost = c_costs(folder, observations(env_id, reference()), work)
            sc = next(s for s in SCENARIOS if s.env_id == env_id)
            agreement = {a.runtime: a for a in compare(folder, reference, sc, EPISODES, SEED)}
            flops = int(info["flops_per_step"])
            row = {"policy": name, "env_id": env_id, "kind": kind or "learned", "scenario": sc.name, "policy_class": info["policy"],
                   "state_floats": info["state_size"], "flops_per_step": flops, "onnx_bytes": info["bytes"]["onnx_file"],
                   **cost, "m4_estimate_us": flops / M4_MFLOPS, "max_abs_diff_c": agreement["CPolicy"].max_abs_diff,
                   "max_abs_diff_onnx": agreement["OnnxPolicy"].max_abs_diff, "steps_compared": agreement["CPolicy"].steps,
                   "same_outcomes_c": agreement["CPolicy"].same_outcomes, "same_outcomes_onnx": agreement["OnnxPolicy"].same_outcomes,
                   "python_successes": int(agreement["CPolicy"].reference_success.sum()), "episodes": EPISODES}
            rows.append(row)
            print(f"{name}: {cost['ns_per_step']:.0f} ns/step, {flops} FLOPs, flash {cost['flash_bytes']} B, "
                  f"RAM {cost['ram_bytes']} B, diff C {row['max_abs_diff_c']:.1e} ONNX {row['max_abs_diff_onnx']:.1e}", flush=True)
    record = {"command": "python training/experiments/export_costs.py --out " + args.out, "episodes": EPISODES, "seed": SEED,
              "m4_mflops_assumed": M4_MFLOPS, "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}",
              "beside": "nothing else ran (one process)", "rows": rows}
    (out / "costs.json").write_text(json.dumps(record, indent=1) + "\n")
    lines = ["| policy | state (floats) | FLOPs / step | ONNX (kB) | C flash (kB) | C RAM (kB) | C step (µs, x86-64) | Cortex-M4 est. (µs) "
             "| max abs diff C / ONNX | same outcome C / ONNX (Python successes) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['policy']} | {r['state_floats']} | {r['flops_per_step']:,} | {r['onnx_bytes'] / 1000:.0f} | "
                     f"{r['flash_bytes'] / 1000:.0f} | {r['ram_bytes'] / 1000:.1f} | {r['ns_per_step'] / 1000:.2f} | "
                     f"{r['m4_estimate_us']:.0f} | {r['max_abs_diff_c']:.1e} / {r['max_abs_diff_onnx']:.1e} | "
                     f"{r['same_outcomes_c']}/{r['episodes']} / {r['same_outcomes_onnx']}/{r['episodes']} ({r['python_successes']}) |")
    (out / "costs.md").write_text("\n".join(lines) + "\n")
    print(out / "costs.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
