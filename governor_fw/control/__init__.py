"""Pure control law of the governor firmware: PID kernels, analog-equivalent
structure, error signal and limits, adaptive gain table, Kaplan cam, mode
state machine and the whole control-law tick (``governor.GovernorLaw``).

No I/O, no clock, no globals; all state allocated at init.
"""

from governor_fw.control.governor import (  # noqa: F401
    GovernorConfig,
    GovernorInputs,
    GovernorLaw,
    GovernorOutputs,
)
