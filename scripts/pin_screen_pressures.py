"""Write tests/data/screen_pins.json: the default (frame) screen's switching pressures on
seeded random designs, as a REGRESSION PIN (values copied from the code's own output, not
a physical reference): `tests/test_screen_pins.py` holds later code to them within the
tolerance it states, so a speed change that moves an answer is caught.

Run from the repository root: `python scripts/pin_screen_pressures.py [N]` (default 120).
The pins in the repository were written at commit d90d630 (main before the speed2 work) and
re-written on branch frame7 when the frame began to locate its folds (the loop ends at the
fold's turning point, not the last height reached): 42 of the 106 screened designs' right
closing pressures moved, each at a located fold; no other key moved by more than 1e-6 of P_L.
Re-written again when a fold within 5 % of a height step past a grid height began to end the
path in that height's place (before, the fold was dropped): random50 and random57's right
closing pressures rose 2.4 % and 2.1 % (0.23 and 0.07 of P_L); nothing else moved.
Re-written again when the frame's continuation stopped using the first step's secant (the
force's ramp from rest) as the next step's predictor, and began to locate a fold that lies
before a path's second height: random34, random45 and random106 now screen (they were refused);
random10, random46, random56, random93, random96, random117 and random118 moved (README, section
mechanics: each against the FE); nothing else moved by more than 1e-6 of P_L.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mehpp_cad.bench.section import random_designs  # noqa: E402
from mehpp_cad.screen import screen_batch_or_errors  # noqa: E402

KEYS = ("right.p_close_kpa", "right.p_open_kpa", "left.p_close_kpa", "left.p_open_kpa")


def pins(n: int, seed: int = 2026) -> list[dict]:
    out = []
    for d in random_designs(n, seed=seed):
        r = screen_batch_or_errors([d])[0]   # one by one: no batch effect in the pins
        if isinstance(r, Exception):
            out.append({"name": d.name, "hash": d.content_hash, "error": type(r).__name__})
            continue
        s = r.section
        out.append({"name": d.name, "hash": d.content_hash, "error": None,
                    "right.p_close_kpa": s.kpa(s.right.p_close), "right.p_open_kpa": s.kpa(s.right.p_open),
                    "left.p_close_kpa": s.kpa(s.left.p_close), "left.p_open_kpa": s.kpa(s.left.p_open),
                    "right.classification": str(s.right.classification),
                    "peristaltic": s.sequence.peristaltic, "k_secant": s.k_secant})
    return out


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 120
    data = {"seed": 2026, "n": n, "note": "regression pin: the frame screen's own output at d90d630, "
            "re-written on frame7 (the frame's located folds) and when a fold next to a grid height "
            "began to end the path in the height's place, and when the frame stopped using the ramp step's "
            "secant as a predictor and began to locate folds before a path's second height",
            "designs": pins(n)}
    (ROOT / "tests" / "data" / "screen_pins.json").write_text(json.dumps(data, indent=1) + "\n")
    print(sum(1 for d in data["designs"] if d["error"] is None), "screened of", n)
