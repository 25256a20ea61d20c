"""How much of the baseline's cycle-to-cycle wander on the default (deformed) lumen is the solver's:
a fixed 40-cycle cells-tier run per tolerance, the net volume's mean, standard deviation and range
over cycles 21-40 (README: The lumen's conductance). A study, not part of the tool.

    python scripts/cycle_noise.py 1e-3 3e-4 1e-4 3e-5
"""

from __future__ import annotations

import sys
import time
import warnings

import numpy as np

from mehpp_cad.design import load_design
from mehpp_cad.flow import setup
from mehpp_cad.flow.api import design_verdict
from mehpp_cad.flow.integrate import integrate_cycles


def main(tolerances: list[float]) -> None:
    warnings.filterwarnings("ignore")
    d = load_design("designs/baseline.toml")
    model = setup.pump_model(d, design_verdict(d), setup.FlowSettings())
    for rtol in tolerances:
        c = time.process_time()
        run = integrate_cycles(model, max_cycles=40, rtol=rtol, fixed=True)
        net = np.array([r.net_out for r in run.cycles])[20:] * 1e9
        print(f"rtol {rtol:g}: mean {net.mean():.2f} uL per cycle, sd {net.std():.2f}, "
              f"range {net.min():.1f} to {net.max():.1f}; {time.process_time() - c:.0f} s CPU", flush=True)


if __name__ == "__main__":
    main([float(x) for x in sys.argv[1:]] or [1e-3, 1e-4])
