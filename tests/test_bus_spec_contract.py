"""The `--bus` spec strings, parsed twice on purpose: by the firmware (governor_fw/hal/busspec.py)
and by the plant/bench side (hil/netns.py), which never import each other. This contract pins
both parsers to the same cases, the error paths and the open errors without hardware."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from governor_fw.hal import busspec
from hil import netns

ROOT = Path(__file__).resolve().parent.parent

GOOD = [
    ("socketcan:vcan0", {"interface": "socketcan", "channel": "vcan0"}),
    ("socketcan:can0,bitrate=500000", {"interface": "socketcan", "channel": "can0", "bitrate": 500000}),
    ("pcan:PCAN_USBBUS1,bitrate=500000", {"interface": "pcan", "channel": "PCAN_USBBUS1", "bitrate": 500000}),
    ("slcan:/dev/ttyACM0,bitrate=500000", {"interface": "slcan", "channel": "/dev/ttyACM0", "bitrate": 500000}),
    ("kvaser:0", {"interface": "kvaser", "channel": "0"}),
    ("vector:0,app_name=CANalyzer,fd=true,data_bitrate=2000000,sjw_abr=0x10",
     {"interface": "vector", "channel": "0", "app_name": "CANalyzer", "fd": True, "data_bitrate": 2000000,
      "sjw_abr": 16}),
    ("gs_usb:canable,index=0", {"interface": "gs_usb", "channel": "canable", "index": 0}),
    ("serial:/dev/ttyUSB0,baudrate=115200,timeout=0.1",
     {"interface": "serial", "channel": "/dev/ttyUSB0", "baudrate": 115200, "timeout": 0.1}),
    ("virtual", {"interface": "virtual", "channel": "governor"}),
    ("virtual:x", {"interface": "virtual", "channel": "x"}),
    ("udp_multicast", {"interface": "udp_multicast", "channel": "239.74.163.2", "port": 43113}),
    ("udp_multicast:239.1.2.3:5000", {"interface": "udp_multicast", "channel": "239.1.2.3", "port": 5000}),
]

BAD = ["", "   ", "nosuchcan:0", "can0", "socketcan", "socketcan:", "pcan:X,bitrate", "pcan:X,=5",
       "pcan:X,bit rate=5", "pcan:X,channel=Y", "pcan:X,can_filters=1", "pcan:X,receive_own_messages=true",
       "virtual:a:b", "virtual:a,x=1", "udp_multicast:10.0.0.1", "udp_multicast:ff15::1",
       "udp_multicast:239.1.2.3:0", "udp_multicast:239.1.2.3:x", "udp_multicast:239.1.2.3:5000:1",
       "udp_multicast:239.1.2.3,port=1"]


@pytest.mark.parametrize("spec, expected", GOOD)
def test_both_parsers_agree_on_good_specs(spec, expected):
    fw = busspec.parse_bus_spec(spec)
    if expected["interface"] == "udp_multicast":
        assert fw.pop("fd") is False and fw.pop("hop_limit") == 0
    assert fw == expected
    assert netns.parse_bus_spec(spec) == expected


@pytest.mark.parametrize("spec", BAD)
def test_both_parsers_refuse_bad_specs(spec):
    with pytest.raises(busspec.BusSpecError):
        busspec.parse_bus_spec(spec)
    with pytest.raises(ValueError):
        netns.parse_bus_spec(spec)


def test_unknown_interface_names_the_known_ones():
    with pytest.raises(busspec.BusSpecError, match="python-can has no interface 'pcann'.*pcan"):
        busspec.parse_bus_spec("pcann:PCAN_USBBUS1")
    with pytest.raises(ValueError, match="python-can has no interface 'pcann'.*pcan"):
        netns.parse_bus_spec("pcann:PCAN_USBBUS1")


@pytest.mark.parametrize("spec", ["pcan:PCAN_USBBUS1,bitrate=500000", "kvaser:0", "slcan:/dev/ttyACM9,bitrate=500000"])
def test_missing_adapter_is_a_clear_open_error(spec):
    """No adapter / vendor library on this machine: one message with the cause and a hint
    (python-can's drivers raise OSError, CanError, ImportError, even NameError)."""
    with pytest.raises(busspec.BusOpenError, match=r"cannot open the \w+ bus: .*adapter connected"):
        busspec.open_bus(spec).shutdown()
    with pytest.raises(netns.BusOpenError, match="adapter connected"):
        netns.open_bus(spec).shutdown()


@pytest.mark.parametrize("command", [["governor_fw.cli", "run", "--ticks", "1", "--mavlink", "none"],
                                     ["hil.plant.cli", "node", "--plant",
                                      str(ROOT / "configs" / "plants" / "francis_medium_head.toml")]])
def test_commands_name_a_missing_adapter_in_one_line(command):
    done = subprocess.run([sys.executable, "-m", *command, "--bus", "pcan:PCAN_USBBUS1,bitrate=500000"],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert done.returncode in (1, 2), done.stderr
    lines = [line for line in done.stderr.splitlines() if "pcan" in line]
    assert len(lines) == 1 and "adapter connected" in lines[0], done.stderr
    assert "Traceback" not in done.stderr
