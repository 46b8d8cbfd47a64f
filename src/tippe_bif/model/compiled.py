"""Deprecated location of `tippe_bif.compiled` (the run-time C compiler of CasADi Functions), kept as an alias.

Acceleration code lives outside model/ (CasADi expressions, no I/O); this module IS `tippe_bif.compiled`
(the same module object), so old imports and monkeypatches keep working.
"""

import sys

from tippe_bif import compiled

sys.modules[__name__] = compiled
