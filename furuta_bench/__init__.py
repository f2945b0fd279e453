"""furuta-bench: MuJoCo plants, analytic models and a benchmark harness for Furuta pendulums.

``import furuta_bench`` stays light: it never imports ``furuta_controllers`` (the judge does
not depend on the contestants) nor ``rerun``.
"""

from furuta_bench.errors import ConfigError
from furuta_bench.params import QUBE_SERVO2, SRV02_ROTPEN, FurutaParams, params_for

__all__ = ["ConfigError", "FurutaParams", "QUBE_SERVO2", "SRV02_ROTPEN", "params_for", "__version__"]
__version__ = "0.1.0"
