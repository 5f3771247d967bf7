"""Which parameters act on a running law, and that they reach it only through its public
GovernorLaw.reconfigure (params.mapping.apply_live)."""

from __future__ import annotations

import inspect
import re

from governor_fw.control.governor import BOOT_FIELDS, RECONFIGURABLE_FIELDS, GovernorConfig, GovernorInputs, \
    GovernorLaw
from governor_fw.params import PARAMS, ParamStore, mapping
from governor_fw.params.mapping import LIVE_FIELDS, apply_live, governor_config, live_kind


def test_live_fields_are_taken_over_by_the_running_law():
    """Each live field is read from the config record every tick, or pushed into its block (or the
    gain sets re-applied) when a staged configuration is taken over."""
    # the tick's phases, the take-over of a staged configuration and the gain-apply path:
    # every method but the constructor and reconfigure() (which reads the *new* config)
    ticked = [f for n, f in vars(GovernorLaw).items()
              if inspect.isfunction(getattr(f, "__func__", f)) and n not in ("__init__", "reconfigure")]
    assert {"step", "_take_staged", "_apply_gains"} <= {getattr(f, "__func__", f).__name__ for f in ticked}
    read = set()
    for f in ticked:
        read |= set(re.findall(r"\bcfg\.(\w+)", inspect.getsource(getattr(f, "__func__", f))))
    read |= set(re.findall(r"\bcfg\.(signal_loss_time)", inspect.getsource(GovernorLaw.reconfigure)))
    gains = {n for _s, names in mapping.GAIN_FIELDS for n in names}
    missing = LIVE_FIELDS - read - gains
    assert not missing, f"GovernorLaw no longer uses {sorted(missing)} after a reconfigure: not live"
    assert LIVE_FIELDS == set(RECONFIGURABLE_FIELDS)
    # every config field is either live or boot, never both
    from dataclasses import fields
    names = {f.name for f in fields(GovernorConfig)}
    assert set(RECONFIGURABLE_FIELDS) | set(BOOT_FIELDS) == names
    assert not set(RECONFIGURABLE_FIELDS) & set(BOOT_FIELDS)


def test_apply_live_uses_only_the_public_reconfigure():
    src = inspect.getsource(mapping)
    assert not re.search(r"\blaw\._", src), "params.mapping reaches into GovernorLaw's private state"
    assert "law.reconfigure(" in inspect.getsource(mapping.apply_live)


def test_every_parameter_has_an_application_kind():
    kinds = {d.name: live_kind(d) for d in PARAMS}
    assert set(kinds.values()) <= {"live", "command", "boot"}
    assert kinds["GC_BT"] == kinds["NL_TN"] == kinds["OPEN_LIMIT"] == kinds["TLM_RATE_HZ"] == "live"
    assert kinds["SIG_LOSS_S"] == kinds["START_REL_SPD"] == kinds["SERVO_T"] == "live"
    assert kinds["GOV_ALGO"] == kinds["ADT_ENABLE"] == "command"
    assert kinds["FCAP_CLK_HZ"] == kinds["GATE_RATE_MAX"] == kinds["MAV_SYSID"] == kinds["NL_GATE"] == "boot"


def _at_no_load(store):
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
    return law, inp, out


def test_apply_live_threshold_and_gain_without_a_bump():
    store = ParamStore()
    assert store.set("GATE_RATE_MAX", 0.2)[0]      # the crude rig has no servomotor: a 5 s stroke keeps it quiet
    law, inp, out = _at_no_load(store)
    y0, kp0 = out.gate_cmd, out.kp
    assert store.set("NL_BT", 0.25)[0] and store.set("SYNC_WINDOW", 0.004)[0] and store.set("GATE_RATE_MAX", 0.5)[0]
    apply_live(law, store)
    assert law.reconfigure_pending and law.config.no_load_temporary_droop == 0.5   # staged, not yet running
    out = law.step(inp)
    assert not law.reconfigure_pending
    assert law.config.sync_window == 0.004 and law.config.no_load_temporary_droop == 0.25
    assert law.config.gate_rate_max == 0.2                                        # boot field: next boot
    assert abs(out.kp - 2 * kp0) < 1e-9 and abs(out.gate_cmd - y0) < 0.01


def test_apply_live_refused_leaves_the_law_running_as_it_was():
    store = ParamStore()
    law, inp, out = _at_no_load(store)
    before = (law.config.no_load_temporary_droop, out.kp)
    store.values[store_index("GC_TN")] = 20.0          # bypassing the store's validator: the law's rule refuses
    try:
        apply_live(law, store)
    except ValueError as exc:
        assert "acceleration_time" in str(exc)
    else:
        raise AssertionError("a config the law's rules reject was applied")
    assert not law.reconfigure_pending
    out = law.step(inp)
    assert (law.config.no_load_temporary_droop, out.kp) == before and law.config.acceleration_time == 0.0


def store_index(name):
    from governor_fw.params import INDEX
    return INDEX[name]


def test_the_firmware_guards_the_store_with_the_law_rules_and_applies_live_changes():
    """The firmware image, not the ground link, owns both ends: the law's validator on the store from
    boot, and the live parameters carried into the law by its background work when the store's
    generation moves (the link only changes the store)."""
    import can

    from governor_fw.app import Firmware, FirmwareSettings
    store = ParamStore()
    law = GovernorLaw(governor_config(store))
    bus = can.Bus(interface="virtual", channel="params-live-firmware")
    fw = Firmware(FirmwareSettings(ticks=1), bus, law, store=store)
    try:
        ok, reason = store.set("GC_TN", 20.0)             # the law's cross-field rule
        assert not ok and "GovernorConfig" in reason and store.get("GC_TN") == 0.0
        fw.background(0)
        assert not law.reconfigure_pending                 # nothing changed: nothing staged
        assert store.set("NL_BT", 0.4)[0]
        fw.background(1)
        assert law.reconfigure_pending and law.config.no_load_temporary_droop == 0.5
        law.step(GovernorInputs())
        assert law.config.no_load_temporary_droop == 0.4 and not law.reconfigure_pending
    finally:
        fw.shutdown()
