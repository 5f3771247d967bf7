"""The plant process (`hil-plant node`): the hydro unit and its remote I/O boards on the bus
(docs/DESIGN.md "CAN bus", "Scenario files", "I/O board conventions").

    cli.py           the command: options, NodeSettings, main
    cycle.py         PlantNode: SYNC/RPDO handling, advance, sample, send, trace rows
    boards.py        I/O boards: readings -> mA/counts, D/A commands -> pu
    faults.py        injected signal, mA/count and frame faults
    unit_control.py  LCU pulses and set points, synchronizer, field breaker, ESD trip
    site.py          load, grid frequency, static head (with ramps)
    receive.py       receive thread (heartbeat producer) and listener
    supervise.py     wall-clock supervision, free run, exit status
    frames.py        the DBC: messages, signals, value tables
"""
from hil.node.cli import (  # noqa: F401  (the names other modules and tests import from hil.node)
    NodeConfigError, NodeSettings, _check_plant_events, build_parser, main)
from hil.node.cycle import TRACE_COLUMNS, PlantNode  # noqa: F401
from hil.node.frames import NMT_BOOT, NMT_OPERATIONAL, NMT_PREOP, NMT_STOPPED  # noqa: F401
from hil.node.receive import HEARTBEAT_PERIOD, _Listener, _Receiver  # noqa: F401
from hil.node.site import _ramp_toward  # noqa: F401
