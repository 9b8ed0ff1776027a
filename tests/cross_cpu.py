"""What agrees across CPUs: the environment that switches this CPU's wider SIMD kernels off, the
learned agent's pinned figure with the precision it holds to, and the measured deviations of every
stored regression reference.

numpy dispatches its kernels at run time to the widest SIMD extension the CPU has (X86_V3 = AVX2,
X86_V4 = AVX-512 on x86-64), torch likewise (its ATen kernels, and MKL's GEMM behind ``nn.Linear``).
Each path rounds the last bits differently, and a closed loop of 1000 steps amplifies that. With the
dispatch held to the baseline every CPU runs the same kernels, so a machine with AVX-512 checks what
one with AVX2 (or less) computes (tests/test_portability.py). ``python tests/cross_cpu.py`` prints
each reference's largest deviation from its stored values under this CPU's dispatch and under the
baseline dispatch (README, "Reproducibility").
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

SHIPPED_PPO_PAPER_IAE = 0.06660699143341761
"""The shipped PPO's IAE on the paper scenario, measured with the pickled model before its conversion,
on an AVX-512 CPU (Intel Xeon)."""
SHIPPED_PPO_RTOL = 5e-3
"""The precision that IAE holds to across CPUs: an AVX2 CPU (AMD EPYC) gives 0.0665606, 7.0e-4 below
it, and that CPU's own dispatch and the baseline dispatch agree to 1e-14. A conversion that loses the
normalization scores 5.22."""


def shipped_ppo_paper_iae() -> float:
    """The shipped PPO's IAE over the paper scenario's episode (eq. 42)."""
    from wmr_baselines import make_agent
    from wmr_bench.tuning import rollout

    return float(rollout(make_agent("ppo"), scenario="paper").iae()[0])


def features_beyond_baseline() -> list[str]:
    """The dispatch targets of this numpy that this CPU has and this process uses (numpy's names, e.g.
    X86_V3, AVX512_ICL); a target switched off by ``NPY_DISABLE_CPU_FEATURES`` is not among them."""
    from numpy._core import _multiarray_umath as umath

    return [name for name in umath.__cpu_dispatch__ if umath.__cpu_features__.get(name)]


def baseline_dispatch_environment() -> dict[str, str]:
    """``os.environ`` with numpy's, torch's and MKL's dispatch held to the baseline, on one thread: the
    targets in use switched off, beside any this process already runs without."""
    already = os.environ.get("NPY_DISABLE_CPU_FEATURES", "").replace(",", " ").split()
    disabled = " ".join(dict.fromkeys([*already, *features_beyond_baseline()]))
    return {**os.environ, "NPY_DISABLE_CPU_FEATURES": disabled, "ATEN_CPU_CAPABILITY": "default", "MKL_ENABLE_INSTRUCTIONS": "SSE4_2",
            "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}  # fmt: skip


def measured_deviations() -> dict[str, dict[str, float]]:
    """Each stored reference's largest deviation from what this process computes."""
    import numpy as np
    import test_default_reference as default
    import test_round_off as round_off

    stored = np.load(round_off.DIGEST)
    worst = max(float(np.max(np.abs(value - stored[key]))) for key, value in round_off.digest().items() if not key.endswith("/ended"))
    iae = shipped_ppo_paper_iae()
    return {"default_env_reference": default.deviations(default.all_runs(), np.load(default.REFERENCE)),
            "round_off": {"abs": worst},
            "shipped_ppo_paper_iae": {"value": iae, "rel": abs(iae - SHIPPED_PPO_PAPER_IAE) / SHIPPED_PPO_PAPER_IAE}}  # fmt: skip


def main() -> None:
    if sys.argv[1:] == ["--json"]:
        print(json.dumps(measured_deviations()))
        return
    for label, env in (("this CPU's dispatch", dict(os.environ)), ("baseline dispatch", baseline_dispatch_environment())):
        done = subprocess.run([sys.executable, __file__, "--json"], env=env, capture_output=True, text=True, check=True)
        print(f"{label} (off: {env.get('NPY_DISABLE_CPU_FEATURES') or 'nothing'}): {done.stdout.strip()}")


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).parent))
    main()
