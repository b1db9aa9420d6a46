"""Do the unit tests catch a wrong equation? Apply known-wrong edits to a copy and see.

    .venv/bin/python tests/mutation_check.py            # every mutation below
    .venv/bin/python tests/mutation_check.py drop_beta  # one of them

Each mutation is one textual edit of the source (an equation or rule written wrongly), made in
a temporary copy of the tracked files; the fast tier (``-m "not slow"``) of the unit tests of
the module it breaks then runs there. A mutation that leaves those tests green is a hole in
the suite. Not collected by pytest (no ``test_`` prefix); stdlib only, run with the venv's
Python so that the copy imports the installed dependencies.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutation:
    name: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]  # unit tests of the module it breaks


MUTATIONS = (
    Mutation("swap_alpha_cx_cy", "nmpc/mpc_problem.py",
             "alpha = np.array([w.alpha_cx, w.alpha_cy,", "alpha = np.array([w.alpha_cy, w.alpha_cx,",
             ("tests/nmpc",)),
    Mutation("drop_beta", "nmpc/mpc_problem.py",
             "g_acc = pred.P_pu.T @ (alpha * (pos_free - R)) + pred.P_vu.T @ (beta * vel_free)",
             "g_acc = pred.P_pu.T @ (alpha * (pos_free - R))", ("tests/nmpc",)),
    Mutation("straight_line_reference", "nmpc/references.py",
             "x = support + A * np.cosh(omega * t) + B * np.sinh(omega * t)",
             "x = start + (end - start) * t / np.where(safe, duration, 1.0)", ("tests/nmpc",)),
    Mutation("unclamped_cop_dynamics", "ipf_env/ipf/plant.py",
             "sx = px + (Iy * ap / m - fx * hz) / gz\n                    sy = py + (-Ix * ar / m - fy * hz) / gz",
             "sx = pxd + (Iy * ap / m - fx * hz) / gz\n                    sy = pyd + (-Ix * ar / m - fy * hz) / gz",
             ("tests/ipf_env/test_plant.py",)),
    Mutation("no_push_in_x", "ipf_env/ipf/plant.py",
             "sx = px + (Iy * ap / m - fx * hz) / gz", "sx = px + (Iy * ap / m) / gz",
             ("tests/ipf_env/test_plant.py",)),
    Mutation("triple_fall_distance", "ipf_env/ipf/plant.py",
             "horizontal > self.options.fall_distance", "horizontal > 3 * self.options.fall_distance",
             ("tests/ipf_env/test_plant.py",)),
    # beyond the six of the issue: the same equations and rules, other errors
    Mutation("lateral_dcm_bound_swapped", "nmpc/gait.py",
             "lo = (E * w_min - w_max) / (E * E - 1.0)", "lo = (E * w_max - w_min) / (E * E - 1.0) - 0.01",
             ("tests/nmpc",)),
    Mutation("sagittal_dcm_bound_e_not_e_minus_1", "nmpc/gait.py",
             "e = math.exp(omega * step_duration) - 1.0", "e = math.exp(omega * step_duration)",
             ("tests/nmpc",)),
    Mutation("gamma_missing", "nmpc/mpc_problem.py",
             '+ getattr(w, f"gamma_{name}") * eye', "+ 0.0 * eye", ("tests/nmpc",)),
    Mutation("fall_height_ignored", "ipf_env/ipf/plant.py",
             "or height < self.options.fall_height", "or height < 0.0", ("tests/ipf_env/test_plant.py",)),
    Mutation("wilson_without_centre_correction", "tuning/sweep.py",
             "centre = (p + z * z / (2 * n)) / den", "centre = p", ("tests/tuning/test_statistics.py",)),
    Mutation("reward_upright_uses_rates", "ipf_env/envs/push_recovery.py",
             '"upright": -self.config.upright_weight * float(np.sum(st.angles**2)),',
             '"upright": -self.config.upright_weight * float(np.sum(st.angle_rates**2)),',
             ("tests/ipf_env/test_push_env.py",)),
    Mutation("swing_reach_without_time", "nmpc/mpc_problem.py",
             "reach = config.timing.swing_speed * t_rem", "reach = config.timing.swing_speed",
             ("tests/nmpc/test_timing.py",)),
    Mutation("corner_jacobian_sign", "ipf_env/coman/qp_pieces.py",
             "Jc[3 * c] = Jp[0] + r[2] * Jr[1] - r[1] * Jr[2]", "Jc[3 * c] = Jp[0] - r[2] * Jr[1] + r[1] * Jr[2]",
             ("tests/ipf_env/test_qp_pieces.py",)),
)


def tracked_copy(dest: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                           check=True, capture_output=True).stdout.split(b"\0")
    for f in filter(None, files):
        src = ROOT / f.decode()
        if src.is_file():
            out = dest / f.decode()
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_bytes(src.read_bytes())


def run(mutation: Mutation) -> tuple[bool, str, float]:
    """(caught, first failing test or pytest's last line, seconds)."""
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        tracked_copy(work)
        target = work / mutation.path
        text = target.read_text()
        if text.count(mutation.old) != 1:
            raise SystemExit(f"{mutation.name}: the text to replace is not found exactly once in {mutation.path}")
        target.write_text(text.replace(mutation.old, mutation.new))
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-m", "not slow", "-p", "no:cacheprovider",
                               *mutation.tests], cwd=work, capture_output=True, text=True,
                              env={"MUJOCO_GL": "egl", "PYTHONPATH": str(work), "PATH": "/usr/bin:/bin"})
        seconds = time.perf_counter() - start
        lines = proc.stdout.strip().splitlines()
        failed = [ln.split(" ", 1)[1].split(" - ")[0] for ln in lines if ln.startswith("FAILED ")]
        return proc.returncode != 0, (failed[0] if failed else (lines[-1] if lines else proc.stderr[-300:])), seconds


def main(argv: list[str]) -> int:
    chosen = [m for m in MUTATIONS if not argv or m.name in argv]
    missed = 0
    for m in chosen:
        caught, what, seconds = run(m)
        missed += not caught
        print(f"{'caught' if caught else 'MISSED'}  {m.name:38s} {seconds:5.1f} s  {what}", flush=True)
    print(f"{len(chosen) - missed} of {len(chosen)} mutations caught")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
