"""The physics: crane description, tangents, tensions, drum, kinematics, statics and dynamics.

numpy, scipy and numba only: no rclpy and no message types in this package.

The kernels are compiled by numba with ``cache=True``, keyed on a hash of this package's
kernel files (those that define compiled functions) wherever it is installed
(:mod:`crane_dynamics.model.jit_cache`, set up here before any kernel is defined).
"""

from crane_dynamics.model import jit_cache as _jit_cache

_jit_cache.configure()
