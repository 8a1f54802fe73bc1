"""The kernels (core/numerics/jit.py) are the only implementation of the cycle: without numba the same
functions run as plain Python and must give the compiled results."""

import json
import subprocess
import sys

import numpy as np

from lwa4_posture_control.core.numerics import jit

# One controller cycle per objective kind (compiled force objective, numpy objective), one
# simulator step and one direction-filter step; prints every number they produce.
CYCLES = """
import json, sys
import numpy as np
from lwa4_posture_control.core.numerics import jit
from lwa4_posture_control.core.control.controller import Gains, PostureController
from lwa4_posture_control.core.offline.experiment import PAPER_Q0
from lwa4_posture_control.core.control.force_direction import ForceDirection
from lwa4_posture_control.core.robot.model import ArmModel
from lwa4_posture_control.core.robot.simulator import ArmSimulator
model = ArmModel()
q = np.array(PAPER_Q0) + 0.1
q[2] = model.limits.upper[2] - 0.05
qd = np.linspace(-0.4, 0.5, model.n)
x = model.tip_position(q) + 0.01
numbers = []
for objective in ("minimize_force", "minimize_effective_mass"):
    controller = PostureController(model, objective, Gains(k=50.0), "paper")
    out = controller.compute(q, qd, x, [0.3, 0.2, 0.1], [0.1, 0.0, 0.0], [1.0, 2.0, 0.5], [0.1, 0.0, 0.2])
    numbers += out.values.tolist()
sim = ArmSimulator(model, q, qd, friction=0.1)
sim.step(out.tau * 5.0, 2e-3)
numbers += sim.q.tolist() + sim.qd.tolist() + [sim.violations.effort_clamped, sim.violations.position]
direction = ForceDirection()
direction.offer_human((0.5, 0.2, 0.6), 0.0, x)
for u in direction.update(x, 0.01):
    numbers += u.tolist()
print(json.dumps({"compiled": jit.COMPILED, "numbers": numbers}))
"""


def _run(prelude: str) -> dict:
    done = subprocess.run([sys.executable, "-c", prelude + CYCLES], capture_output=True, text=True,
                          check=True, timeout=120)
    return json.loads(done.stdout.splitlines()[-1])


def test_plain_python_kernels_give_the_compiled_results():
    compiled = _run("")
    plain = _run("import sys; sys.modules['numba'] = None  # as if numba were not installed\n")
    assert compiled["compiled"] is jit.COMPILED
    assert plain["compiled"] is False
    a, b = np.array(compiled["numbers"]), np.array(plain["numbers"])
    assert a.shape == b.shape and np.all(np.isfinite(a))
    assert np.allclose(a, b, rtol=1e-12, atol=1e-12)
