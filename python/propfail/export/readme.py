"""The `README.md` of an export folder: what an embedded engineer needs to call the policy."""

from __future__ import annotations

from typing import Any

from .. import _core

__all__ = ["readme"]


def readme(info: dict[str, Any]) -> str:
    rate = info.get("control_hz")
    period = f"{1000.0 / rate:g} ms ({rate:g} Hz)" if rate else "the control period of its env"
    b = info["bytes"]
    rows = "\n".join(f"| {a}..{c - 1} | `{name}` | {unit} | {what} |" for name, a, c, unit, what in _core.OBS_LAYOUT)
    slots = "\n".join(f"| {s['offset']}..{s['offset'] + s['size'] - 1} | `{s['name']}` |" for s in info["state_slots"])
    source = [f"- env id: `{info['env_id']}`; kind: {info['kind']} (`{info['policy']}`)",
              f"- exported by propfail {info['propfail_version']}"]
    if info.get("folder"):
        source.append(f"- policy folder: `{info['folder']}`, training seed {info.get('seed')}")
    if info.get("network_sha256"):
        source.append(f"- network: SHA-256 of its `policy.pth` {info['network_sha256']}")
    limits = (f" (its env's: f_min = {info['f_min_N']:g} N, f_max = {info['f_max_N']:g} N)" if info.get("f_max_N") else "")
    return f"""# {info['env_id']}: {info['kind']} policy, exported

The whole decision of the policy, from one observation and its memory to the four motor
commands: {"the feature map, the observation normalisation, the network and the clip" if info['policy'] == 'LearnedPolicy'
           else "the paper's cascade (outer loop, orbit filter, spin-up, inner LQR)"}{
           ", with the LQR cascade and the latched hand-over of a residual policy" if 'lqr_window' in {s['name'] for s in info['state_slots']} and info['policy'] == 'LearnedPolicy' else ""}.
Float32 throughout. The same function three ways:

| file | what |
|---|---|
| `policy.onnx` | ONNX (opset 17), batched: inputs `obs` (N, {info['obs_size']}), `state` (N, {info['state_size']}), `start` (N, 1); outputs `action` (N, {info['action_size']}), `next_state` (N, {info['state_size']}) |
| `policy.h`, `policy.c` | C99, no allocation, no libm but `tanhf` / `sqrtf` / `expf`: `propfail_policy_init(&s)` at an episode start, `propfail_policy_step(&s, obs, action)` each period |
| `export.json` | these figures as numbers |

## Calling it

```c
#include "policy.h"

propfail_policy_state s;
propfail_policy_init(&s);                 /* at start-up and after every reset of the vehicle */
for (;;) {{                                /* every {period} */
    float obs[PROPFAIL_POLICY_OBS_SIZE], action[PROPFAIL_POLICY_ACTION_SIZE];
    /* ... fill obs ... */
    propfail_policy_step(&s, obs, action);
    /* ... command the motors ... */
}}
```

ONNX: pass `start` = 1 at an episode's first step (the model then uses its initial state,
which is also in the metadata as `initial_state`), 0 after, and feed `next_state` back as
`state`.

## Building

```sh
cc -std=c99 -O2 -c policy.c                      # the flags the export is tested with (gcc, clang)
arm-none-eabi-gcc -std=c99 -O2 -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -ffp-contract=off -c policy.c
```

Keep each floating-point operation as written: ISO C, no fused multiply-add contraction
(`-ffp-contract=off` where the compiler's mode contracts by default), never `-ffast-math`: a few
quantities are carried in two floats, which contraction or reassociation would undo.

## Rate

Call it once every control period: **{period}**. Its history differences and integrators
assume that period; at another rate the features are wrong.

## Inputs: the observation ({info['obs_size']} float32)

| entries | name | unit | what |
|---|---|---|---|
{rows}

Frames: inertial z up; the body frame's z along the propellers' thrust; propellers 1-4 as the
paper numbers them (1 and 3 on the body x axis). The observation is the env's
(`propfail/{info['env_id'].split('/')[-1]}`): on a vehicle, fill it from the state estimate and
the motor speeds the same way.

## Outputs: the action ({info['action_size']} float32, each in [-1, 1])

Motor i's thrust command: f_i = f_min + (a_i + 1) / 2 (f_max - f_min), with the thrust limits of
the vehicle it was made for{limits}.

## Memory: the state ({info['state_size']} float32)

| entries | name |
|---|---|
{slots if slots else '| - | (none) |'}

## Cost

| figure | value |
|---|---|
| floating-point operations per step | {info['flops_per_step']:,} |
| constants (weights, tables, initial state): flash | {b['constants']:,} bytes |
| state kept between steps: RAM | {b['state']:,} bytes |
| the step's local arrays (stack, at most) | {b['stack']:,} bytes |
| `policy.onnx` | {b.get('onnx_file', 0):,} bytes |

The code itself adds a few kB of flash (docs/export.md measures it, and the step's time).

## Where it came from

{chr(10).join(source)}
"""
