"""Every number of the control law's interface: modes, control modes, algorithms, gain sets,
command and mailbox codes, fault bits and the event word (docs/DESIGN.md, "Control law").

Pure constants, no imports: the law's modules, the firmware, the telemetry and the
C port take the numbers from here and nowhere else.
"""

__all__ = [
    "MODE_STOPPED", "MODE_STARTING", "MODE_NO_LOAD", "MODE_GRID_OPENING", "MODE_GRID_POWER",
    "MODE_GRID_FREQUENCY", "MODE_LOAD_REJECTION", "MODE_NORMAL_STOP", "MODE_EMERGENCY_STOP",
    "MODE_NAMES",
    "CONTROL_NONE", "CONTROL_OPENING", "CONTROL_POWER", "CONTROL_FREQUENCY",
    "ALGORITHM_POSITIONAL", "ALGORITHM_INCREMENTAL", "ALGORITHM_PSEUDO_INCREMENTAL",
    "ALGORITHM_ANALOG", "ALGORITHM_NAMES",
    "GAINS_NO_LOAD", "GAINS_GRID", "GAINS_ADAPTIVE", "GAINS_POWER",
    "IDENT_OFF", "IDENT_OPEN_LOOP", "IDENT_CLOSED_LOOP", "IDENT_STATE_NAMES",
    "CMD_NONE", "CMD_START", "CMD_STOP", "CMD_ESTOP", "CMD_ESTOP_RESET",
    "CMD_CONTROL_OPENING", "CMD_CONTROL_POWER", "CMD_CONTROL_FREQUENCY",
    "CMD_ALGORITHM_POSITIONAL", "CMD_ALGORITHM_INCREMENTAL",
    "CMD_ALGORITHM_PSEUDO_INCREMENTAL", "CMD_ALGORITHM_ANALOG",
    "CMD_ADAPTIVE_ON", "CMD_ADAPTIVE_OFF", "CMD_FAULT_RESET", "CMD_IDENT_START", "CMD_IDENT_STOP",
    "CMD_POWER_SETPOINT", "CMD_FREQ_SETPOINT",
    "FAULT_SPEED_SIGNAL", "FAULT_GRID_FREQ", "FAULT_GATE_FEEDBACK",
    "FAULT_BLADE_FEEDBACK", "FAULT_POWER_SIGNAL", "FAULT_HEAD_SIGNAL",
    "FAULT_SETPOINT", "FAULT_NAN_INPUT", "FAULT_KERNEL", "FAULT_START_FAILURE",
    "FAULT_OVERSPEED", "FAULT_IO", "FAULT_SPEED_LOST", "GOVERNOR_FAULT_MASK",
    "EV_MODE_CHANGE", "EV_START", "EV_STOP", "EV_ESTOP", "EV_BREAKER_CLOSED",
    "EV_BREAKER_OPENED", "EV_LOAD_REJECTION", "EV_START_FAILED",
    "EV_CONTROL_MODE_CHANGE", "EV_ESTOP_RESET", "EV_REQUEST_IGNORED",
    "EV_ALGORITHM_SWITCH", "EV_GAINS_CHANGED", "EV_SPEED_SOURCE_GRID",
    "EV_COMMAND_REJECTED", "EV_FAULT_RAISED", "EV_FAULT_CLEARED",
    "EV_SYNC_PERMIT", "EV_OPENING_LIMIT", "EV_COMMAND_ACCEPTED", "EV_RECONFIGURED",
    "EV_IDENT_STARTED", "EV_IDENT_DONE", "EV_IDENT_ABORTED", "EV_STUNE_RETUNED",
]

# modes (GovernorOutputs.mode; the transitions are in modes.py)
MODE_STOPPED = 0          # gate closed, waiting for a start request
MODE_STARTING = 1         # start opening limit, until start_release_speed
MODE_NO_LOAD = 2          # speed control, no-load gains, frequency tracking, sync permit
MODE_GRID_OPENING = 3     # breaker closed, opening control (droop b_p on stroke)
MODE_GRID_POWER = 4       # breaker closed, power control (droop e_p on power)
MODE_GRID_FREQUENCY = 5   # breaker closed, frequency control (b_p, no artificial dead band)
MODE_LOAD_REJECTION = 6   # breaker opened while loaded: no-load gains, regain speed
MODE_NORMAL_STOP = 7      # gate closed at a controlled rate
MODE_EMERGENCY_STOP = 8   # gate closed at maximum rate, shutdown solenoid energized
MODE_NAMES = ("stopped", "starting", "no_load", "grid_opening", "grid_power",
              "grid_frequency", "load_rejection", "normal_stop", "emergency_stop")

# grid control mode (control_mode_request DI / command, GovernorOutputs.control_mode);
# 0 = no request
CONTROL_NONE = 0
CONTROL_OPENING = 1
CONTROL_POWER = 2
CONTROL_FREQUENCY = 3

# regulation structure (GovernorConfig.algorithm, GovernorOutputs.algorithm)
ALGORITHM_POSITIONAL = 0
ALGORITHM_INCREMENTAL = 1
ALGORITHM_PSEUDO_INCREMENTAL = 2
ALGORITHM_ANALOG = 3
ALGORITHM_NAMES = ("positional", "incremental", "pseudo_incremental", "analog")

# gain set the kernel runs with (the law's state; reported through kp, ti, td)
GAINS_NO_LOAD = 0         # no-load / load-rejection set (also outside regulation)
GAINS_GRID = 1            # opening and frequency control
GAINS_ADAPTIVE = 2        # the adaptive table's gains (grid operation, table on)
GAINS_POWER = 3           # power control

# identification test state (GovernorOutputs.ident_test; ident_test.py)
IDENT_OFF = 0
IDENT_OPEN_LOOP = 1       # PRBS on the gate, regulator suspended
IDENT_CLOSED_LOOP = 2     # PRBS on the set point
IDENT_STATE_NAMES = ("off", "open_loop", "closed_loop")

# command codes (GovernorInputs.command, from MAVLink; 0 = none)
CMD_NONE = 0
CMD_START = 1
CMD_STOP = 2
CMD_ESTOP = 3
CMD_ESTOP_RESET = 4
CMD_CONTROL_OPENING = 5
CMD_CONTROL_POWER = 6
CMD_CONTROL_FREQUENCY = 7
CMD_ALGORITHM_POSITIONAL = 8
CMD_ALGORITHM_INCREMENTAL = 9
CMD_ALGORITHM_PSEUDO_INCREMENTAL = 10
CMD_ALGORITHM_ANALOG = 11
CMD_ADAPTIVE_ON = 12
CMD_ADAPTIVE_OFF = 13
CMD_FAULT_RESET = 14   # clears the latched faults (start failure, overspeed)
CMD_IDENT_START = 15   # identification test (PRBS, ident_test.py) start
CMD_IDENT_STOP = 16    # ... and stop

# mailbox codes beyond the law's CMD_* (value = set point, pu): the firmware applies them
# to the law's inputs; a ground-station set point overrides the LCU's until the LCU sends
# a different value
CMD_POWER_SETPOINT = 32
CMD_FREQ_SETPOINT = 33

# fault bits (GovernorOutputs.faults: level, this tick)
FAULT_SPEED_SIGNAL = 1 << 0    # unit speed measurement lost (replaced by the grid frequency or none)
FAULT_GRID_FREQ = 1 << 1
FAULT_GATE_FEEDBACK = 1 << 2
FAULT_BLADE_FEEDBACK = 1 << 3
FAULT_POWER_SIGNAL = 1 << 4
FAULT_HEAD_SIGNAL = 1 << 5
FAULT_SETPOINT = 1 << 6        # power or frequency set point invalid (held)
FAULT_NAN_INPUT = 1 << 7       # a non-finite value flagged valid
FAULT_KERNEL = 1 << 8          # the regulation kernel reported a fault
FAULT_START_FAILURE = 1 << 9   # latched until CMD_FAULT_RESET
FAULT_OVERSPEED = 1 << 10      # latched until CMD_FAULT_RESET
FAULT_IO = 1 << 11             # io_faults from the HAL non-zero
FAULT_SPEED_LOST = 1 << 12     # no usable speed at all (no redundant measurement)
# bit -> name of each fault bit above (the firmware's alarm log, the ground station's FAULT texts);
# not in __all__: a lookup table of the Python side, the C port has the bits themselves
FAULT_NAMES = {v: n[len("FAULT_"):] for n, v in tuple(globals().items()) if n.startswith("FAULT_")}
# faults that raise the governor_fault DO and clear `ready`
GOVERNOR_FAULT_MASK = (FAULT_SPEED_SIGNAL | FAULT_GATE_FEEDBACK | FAULT_KERNEL
                       | FAULT_START_FAILURE | FAULT_OVERSPEED | FAULT_IO | FAULT_SPEED_LOST)

# event word (GovernorOutputs.events: what happened this tick)
# bits 0..10: the mode machine (modes.py)
EV_MODE_CHANGE = 1 << 0
EV_START = 1 << 1             # start request accepted
EV_STOP = 1 << 2              # normal stop begun
EV_ESTOP = 1 << 3             # emergency stop begun
EV_BREAKER_CLOSED = 1 << 4
EV_BREAKER_OPENED = 1 << 5
EV_LOAD_REJECTION = 1 << 6
EV_START_FAILED = 1 << 7      # speed did not rise within start_timeout
EV_CONTROL_MODE_CHANGE = 1 << 8
EV_ESTOP_RESET = 1 << 9
EV_REQUEST_IGNORED = 1 << 10  # a start/stop/reset request not allowed in this mode
# bits 16..25: the law (governor.py)
EV_ALGORITHM_SWITCH = 1 << 16
EV_GAINS_CHANGED = 1 << 17       # a different gain set (mode set or adaptive) applied
EV_SPEED_SOURCE_GRID = 1 << 18   # switched to the grid frequency as speed measurement
EV_COMMAND_REJECTED = 1 << 19
EV_FAULT_RAISED = 1 << 20
EV_FAULT_CLEARED = 1 << 21
EV_SYNC_PERMIT = 1 << 22         # sync permit rose this tick
EV_OPENING_LIMIT = 1 << 23       # the opening limit started clipping this tick
EV_COMMAND_ACCEPTED = 1 << 24
EV_RECONFIGURED = 1 << 25        # a configuration staged by reconfigure() took effect this tick
# bits 26..28: the identification test (ident_test.py)
EV_IDENT_STARTED = 1 << 26
EV_IDENT_DONE = 1 << 27          # periods complete or stopped by command
EV_IDENT_ABORTED = 1 << 28       # fault, mode change or speed outside the band
# bit 29: the self-tuning governor (selftune.py)
EV_STUNE_RETUNED = 1 << 29       # the adaptive table's cell was retuned this tick
