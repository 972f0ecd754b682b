"""The physics: crane description, tangents, tensions, drum, kinematics, statics and dynamics.

numpy, scipy and numba only: no rclpy and no message types in this package.

The kernels are compiled by numba with ``cache=True``. numba keys each cached function on its
own file only, so a change in a function it calls from another file would leave it stale; the
cache therefore lives in a directory named after a hash of every source file of this package
(:mod:`crane_dynamics.model.jit_cache`), set here before any kernel is defined.
"""

from crane_dynamics.model import jit_cache as _jit_cache

_jit_cache.configure()
