"""Does the test suite catch a wrong answer? Mutate the screen's thresholds and bounds, one at a time.

    python scripts/mutation_check.py [--only NAME ...] [--list]

Each mutation replaces one exact snippet (it must occur exactly once: the script
stops when the code has moved on) in a temporary copy of the repository, never
in the working tree, and runs the fast test files that cover that piece of
physics with -x. A mutation is *killed* when a test fails, *survived* when they
all pass. Prints a Markdown table; exit 1 if any survived.
"""

from __future__ import annotations

import argparse
import os
import shutil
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
    path: str          # relative to the repository
    old: str           # exact snippet, occurring once
    new: str
    tests: tuple[str, ...]
    equivalent: str = ""   # why no test can kill it (it does not change any result); reported, not failed


MUTATIONS = (
    # a_crit's closed form 8 z1^4 / (3 (1 + (8 r)^(1/5))^5)
    Mutation("a_crit: power 5 -> 4", "mehpp_cad/model.py",
             "(3.0 * (1.0 + (8.0 * r) ** 0.2) ** 5))", "(3.0 * (1.0 + (8.0 * r) ** 0.2) ** 4))",
             ("test_model.py", "test_screen.py")),
    Mutation("a_crit: 8 r -> 7 r", "mehpp_cad/model.py",
             "(3.0 * (1.0 + (8.0 * r) ** 0.2) ** 5))", "(3.0 * (1.0 + (7.0 * r) ** 0.2) ** 5))",
             ("test_model.py", "test_screen.py")),
    Mutation("a_crit: coefficient 8/3 -> 8/3.03 (1 %)", "mehpp_cad/model.py",
             "_out(8.0 * z1**4 / (3.0 *", "_out(8.0 * z1**4 / (3.03 *",
             ("test_model.py", "test_screen.py")),
    Mutation("extrema: double-root tolerance 1e-12 -> 1e-3", "mehpp_cad/model.py",
             "DOUBLE_ROOT_RTOL = 1e-12", "DOUBLE_ROOT_RTOL = 1e-3",
             ("test_model.py", "test_hysteresis.py", "test_loops.py")),
    # the far-field drop rule of the array scenes
    Mutation("far bound: 6 C/R^4 -> 3 C/R^4", "mehpp_cad/magnets/scenes.py",
             "return 6 * mu_0 * m_s * m_t", "return 3 * mu_0 * m_s * m_t",
             ("test_scenes.py", "test_analytic_forces.py")),
    Mutation("far bound: drop the finite-size term (1 + eb) -> 1", "mehpp_cad/magnets/scenes.py",
             "/ dist**4 * (1 + eb)", "/ dist**4 * (1 + 0 * eb)",
             ("test_scenes.py", "test_analytic_forces.py")),
    Mutation("drop rule: sum <= drop_tol -> <= 10 drop_tol", "mehpp_cad/magnets/scenes.py",
             "(np.cumsum(rs, axis=1) <= drop_tol)", "(np.cumsum(rs, axis=1) <= 10 * drop_tol)",
             ("test_scenes.py",)),
    # the power-law fits and their quality
    Mutation("fit: k = sum u / sum u^2 -> sum u / sum u^1.5", "mehpp_cad/fit.py",
             "k = np.sum(u, axis=1) / np.sum(u * u, axis=1)", "k = np.sum(u, axis=1) / np.sum(u ** 1.5, axis=1)",
             ("test_fit.py", "test_screen.py")),
    Mutation("fit quality: R^2 uses SS_res/SS_tot -> SS_res/(2 SS_tot)", "mehpp_cad/fit.py",
             "1.0 - ss_res / np.where(flat, 1.0, ss_tot)", "1.0 - ss_res / np.where(flat, 1.0, 2 * ss_tot)",
             ("test_fit.py",)),
    Mutation("fit quality warning: max rel. error > 0.1 -> > 0.5", "mehpp_cad/screen.py",
             "f.cube.max_rel_error > 0.1", "f.cube.max_rel_error > 0.5",
             ("test_screen.py", "test_fit.py")),
    Mutation("fit quality warning: abs(n - 3) > 0.25 -> > 2.5", "mehpp_cad/screen.py",
             "EXPONENT_WARNING = 0.25", "EXPONENT_WARNING = 2.5",
             ("test_screen.py", "test_fit.py")),
    # the hysteresis loop's classification
    Mutation("loop class: no jumps -> at most one jump is 'no hysteresis'", "mehpp_cad/loops.py",
             "cls = np.where(n_jumps == 0, _NO_HYST", "cls = np.where(n_jumps <= 1, _NO_HYST",
             ("test_loops.py", "test_hysteresis.py"),
             equivalent="no loop has exactly one jump: a leg without a jump follows the curve "
             "monotonically from one contact to the other, so p(z) is non-increasing on [z_in, z_out] "
             "and the other leg has none either (0 of 40,000 random power-law and sampled loops "
             "had one)"),
    Mutation("zero-pressure state (vectorised): p_open > 0 -> >= 0", "mehpp_cad/loops.py",
             "np.where(p_open > 0, _OPEN, _BISTABLE)", "np.where(p_open >= 0, _OPEN, _BISTABLE)",
             ("test_loops.py", "test_hysteresis.py")),
    Mutation("zero-pressure state (tracer): p_close <= 0 -> < 0", "mehpp_cad/hysteresis.py",
             "    if p_close <= 0:\n        return ZeroPressureState.CLOSED",
             "    if p_close < 0:\n        return ZeroPressureState.CLOSED",
             ("test_hysteresis.py", "test_loops.py")),
    # the two-section sequence
    Mutation("sequence: peristaltic when orders agree -> when they differ", "mehpp_cad/hysteresis.py",
             "peristaltic = ~tie & (left_closes_first == left_opens_first)",
             "peristaltic = ~tie & (left_closes_first != left_opens_first)",
             ("test_hysteresis.py", "test_loops.py")),
    Mutation("sequence: left opens first lo >= ro -> lo <= ro", "mehpp_cad/hysteresis.py",
             "left_opens_first = lo >= ro", "left_opens_first = lo <= ro",
             ("test_hysteresis.py", "test_loops.py")),
    Mutation("sequence: left closes first lc <= rc -> lc < rc", "mehpp_cad/hysteresis.py",
             "left_closes_first = lc <= rc", "left_closes_first = lc < rc",
             ("test_hysteresis.py", "test_loops.py"),
             equivalent="differs only where lc == rc, which is a tie: not peristaltic, reason TIE, "
             "direction none, the same controller window (max/min are symmetric); only the listed "
             "order of two simultaneous closings changes"),
    Mutation("controller: window widened by the safety factor -> not widened", "mehpp_cad/hysteresis.py",
             "p_high=c + safety_factor * h,", "p_high=c + h,",
             ("test_hysteresis.py", "test_loops.py")),
    Mutation("controller: window [min open, max close] -> [max open, min close]", "mehpp_cad/hysteresis.py",
             "p_c, p_o = np.maximum(lc, rc), np.minimum(lo, ro)", "p_c, p_o = np.minimum(lc, rc), np.maximum(lo, ro)",
             ("test_hysteresis.py", "test_loops.py")),
    # the contact bounds
    Mutation("contact: z_out = z0 + stop_gap -> z0 + 0.9 stop_gap", "mehpp_cad/design.py",
             "z_out=ch.z0 + hs.stop_gap,", "z_out=ch.z0 + 0.9 * hs.stop_gap,",
             ("test_design.py", "test_screen.py")),
    Mutation("contact: z_in = t - e_i -> 1.05 t - e_i", "mehpp_cad/design.py",
             "z_in = ch.membrane_thickness - e_i", "z_in = 1.05 * ch.membrane_thickness - e_i",
             ("test_design.py", "test_screen.py")),
)


def _copy_repo(dst: Path) -> None:
    ignore = shutil.ignore_patterns(".git", "exports", "__pycache__", "*.pyc", ".venv", ".pytest_cache")
    for name in ("mehpp_cad", "tests", "designs", "scripts", "docs"):
        if (ROOT / name).exists():
            shutil.copytree(ROOT / name, dst / name, ignore=ignore)
    for name in ("README.md", "pyproject.toml"):
        if (ROOT / name).exists():
            shutil.copy2(ROOT / name, dst / name)


def _run_tests(repo: Path, tests: tuple[str, ...]) -> tuple[bool, str]:
    """(all passed, the first failing test's id or '')."""
    env = dict(os.environ, PYTHONPATH=str(repo))
    cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
           *[f"tests/{t}" for t in tests]]
    res = subprocess.run(cmd, cwd=repo, env=env, capture_output=True, text=True)
    failed = ""
    for line in res.stdout.splitlines():
        if line.startswith(("FAILED ", "ERROR ")):
            failed = line.split(" ", 1)[1].split(" - ")[0]
            break
    return res.returncode == 0, failed or (res.stdout.strip().splitlines() or ["?"])[-1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", help="run only mutations whose name contains one of these")
    ap.add_argument("--list", action="store_true", help="list the mutations and exit")
    args = ap.parse_args(argv)
    muts = [m for m in MUTATIONS if not args.only or any(s in m.name for s in args.only)]
    if args.list:
        for m in muts:
            print(f"{m.name}  [{m.path}; {', '.join(m.tests)}]")
        return 0
    rows = []
    with tempfile.TemporaryDirectory(prefix="mehpp-mutation-") as tmp:
        repo = Path(tmp)
        _copy_repo(repo)
        ok, why = _run_tests(repo, tuple(sorted({t for m in muts for t in m.tests})))
        if not ok:
            print(f"the unmutated tests fail ({why}): fix them first", file=sys.stderr)
            return 2
        for m in muts:
            target = repo / m.path
            original = target.read_text()
            if original.count(m.old) != 1:
                print(f"{m.name}: the snippet occurs {original.count(m.old)} times in {m.path}; "
                      "update the mutation", file=sys.stderr)
                return 2
            target.write_text(original.replace(m.old, m.new))
            t0 = time.perf_counter()
            try:
                passed, why = _run_tests(repo, m.tests)
            finally:
                target.write_text(original)
            result = ("equivalent" if m.equivalent else "survived") if passed else "killed"
            rows.append((m, result, why if not passed else m.equivalent,
                         time.perf_counter() - t0))
            print(f"{m.name}: {rows[-1][1]} {rows[-1][2]}", file=sys.stderr, flush=True)
    print("| mutation | file | tests run | result | first failing test (or why it is equivalent) |")
    print("|---|---|---|---|---|")
    for m, result, why, _ in rows:
        print(f"| {m.name} | {m.path} | {', '.join(m.tests)} | {result} | {why} |")
    survived = [m.name for m, r, *_ in rows if r == "survived"]
    killed = sum(r == "killed" for _, r, *_ in rows)
    print(f"\n{killed} of {len(rows)} killed, {len(rows) - killed - len(survived)} equivalent"
          + (f"; survived: {survived}" if survived else ""))
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
