"""The plant process (`hil-plant node`): the hydro unit and its remote I/O boards on the bus."""
from hil.node.cli import (  # noqa: F401  (the names other modules and tests import from hil.node)
    NodeConfigError, NodeSettings, _check_args, _check_plant_events, build_parser, main)
from hil.node.cycle import TRACE_COLUMNS, PlantNode  # noqa: F401
from hil.node.frames import NMT_BOOT, NMT_OPERATIONAL, NMT_PREOP, NMT_STOPPED  # noqa: F401
from hil.node.receive import HEARTBEAT_PERIOD, _Listener, _Receiver  # noqa: F401
from hil.node.site import _ramp_toward  # noqa: F401
