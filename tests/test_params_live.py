"""Which parameters act on a running law, and that those really are read by the law at every tick."""

from __future__ import annotations

import inspect
import re

from governor_fw.control.governor import GovernorInputs, GovernorLaw
from governor_fw.params import PARAMS, ParamStore
from governor_fw.params.mapping import LIVE_FIELDS, apply_live, governor_config, live_kind


def test_live_fields_are_read_from_the_config_in_every_tick():
    src = inspect.getsource(GovernorLaw.step)
    read = set(re.findall(r"\bcfg\.(\w+)", src))
    assert "cfg = self.config" in src
    missing = LIVE_FIELDS - read
    assert not missing, f"GovernorLaw.step no longer reads {sorted(missing)} from its config: not live"


def test_every_parameter_has_an_application_kind():
    kinds = {d.name: live_kind(d) for d in PARAMS}
    assert set(kinds.values()) <= {"live", "command", "boot"}
    assert kinds["GC_BT"] == kinds["NL_TN"] == kinds["OPEN_LIMIT"] == kinds["TLM_RATE_HZ"] == "live"
    assert kinds["GOV_ALGO"] == kinds["ADT_ENABLE"] == "command"
    assert kinds["FCAP_CLK_HZ"] == kinds["GATE_RATE_MAX"] == kinds["MAV_SYSID"] == "boot"


def test_apply_live_threshold_and_gain_without_a_bump():
    store = ParamStore()
    law = GovernorLaw(governor_config(store))
    inp = GovernorInputs(speed=0.0, gate=0.0)
    for k in range(4000):                      # crude open-loop start to no load
        inp.start_request = k == 1
        out = law.step(inp)
        inp.gate = out.gate_cmd
        inp.speed += 0.01 * (4.0 * out.gate_cmd - inp.speed)
        if out.mode == 2 and k > 1500:
            break
    assert out.mode == 2
    y0, kp0 = out.gate_cmd, out.kp
    assert store.set("NL_BT", 0.4)[0] and store.set("SYNC_WINDOW", 0.004)[0]
    apply_live(law, store)
    out = law.step(inp)
    assert law.config.sync_window == 0.004 and law.config.no_load_temporary_droop == 0.4
    assert abs(out.kp - 2 * kp0) < 1e-9 and abs(out.gate_cmd - y0) < 0.01
