"""One bench run from the first process to the last clean-up: the run's namespace, the MAVLink
relay and ground link, the plant node started and waited for, then the firmware, supervised to
the end, everything stopped and closed whatever happened; the run record filled as it goes.
DESIGN.md "CAN bus" (start-up) and "Run directory"."""
from __future__ import annotations

import time
from pathlib import Path

from hil import netns
from hil.bench import c_firmware, commands
from hil.bench.errors import RunError
from hil.bench.inputs import write_firmware_params
from hil.bench.mavlink_wiring import wire_firmware
from hil.bench.processes import spawn, stop_process, supervise, wall_timeout
from hil.bench.ready import READY_TIMEOUT, NodeListener
from hil.bench.recording import firmware_link_counters, last_tick
from hil.bench.run_record import UNRECORDED, ProcessRecord, RunRecord, ready_record
from hil.bench.timing import read_timing
from hil.scenario import Scenario


def execute(scenario: Scenario, out: Path, bus: str, where: netns.BusNamespace, mode: str, speedup: float,
            record: RunRecord, gcs: list[str] | None = None, bench_port: int = 0,
            ready_timeout: float = READY_TIMEOUT, firmware: str = "python", wall_budget: float | None = None,
            core: str = "python", c_build: Path | None = None, core_build: str = "double") -> None:
    """Start the processes, play the scenario, stop them; fills ``record`` (run.json) as it goes.

    ``where``: the bus's namespace (netns.bus_namespace, decided once by the caller);
    ``ready_timeout``, ``wall_budget``: wall s. ``firmware="external"``: a governor the bench did
    not start (a controller on a real bus): only the plant node is started; the bench waits for
    the controller's heartbeat (0x701), and firmware-side events go to the controller's MAVLink
    endpoint, the first ``gcs`` URL (none: they are reported as not applied). ``firmware="c"``: the
    C build ``c_build`` (hil/bench/c_firmware.py: checked by the caller, no MAVLink, the
    parameters as DIR/eeprom.bin, the bus recorded by the plant node)."""
    from hil.bench import audit
    from hil.bench.link import COMMANDS, GroundLink
    from hil.mavlink_relay import MavlinkRelay
    external = firmware == "external"
    epoch = record.time_epoch
    params = write_firmware_params(scenario, out)
    # udp_multicast: a private namespace of this run (ip netns), unless this process already
    # runs in one of its own (the unprivileged user namespace of run(), see netns)
    ns = netns.Namespace() if where is netns.BusNamespace.TO_MAKE else None
    fw_events = scenario.firmware_events()
    link = relay = listener = wiring = eeprom_job = None
    if external:
        fw_argv = None
        if gcs:
            link = GroundLink(gcs[0], fw_events)
            record.mavlink = {"external_controller": gcs[0]}
        elif fw_events:
            record.add_notes([f"{len(fw_events)} firmware-side event(s) not applied: the external controller's "
                              "MAVLink endpoint was not given (--gcs URL)"])
    elif firmware == "c":
        # the image is written while the plant node starts up (both are Python start-ups)
        eeprom_job = c_firmware.start_eeprom(scenario, params, out)
        fw_argv = c_firmware.command(c_build, scenario, bus, mode, speedup, out / c_firmware.EEPROM_NAME)
        record.add_notes(["firmware: the C build (governor-fw-c) booted from eeprom.bin (params.parm saved by "
                          "`governor-fw params import`); it writes no firmware_trace.csv (trace.csv has the plant's "
                          "columns only) and has no MAVLink; bus.blf is the plant node's recording"])
    else:
        wiring = wire_firmware(bench_port, gcs or [], ns is not None)
        # lockstep: the firmware holds where the bench's link plays an event, so each lands on its tick
        hold = mode == "lockstep" and bool(fw_events)
        link = GroundLink(wiring.bench_link_url, fw_events, hold=hold)
        fw_argv = commands.firmware_command(scenario, bus, out, mode, speedup, params, wiring.firmware_url, epoch,
                                            hold=hold, core=core, core_build=core_build)
        record.mavlink = wiring.as_record()
    plant_argv = commands.plant_command(scenario, bus, out, mode, epoch, external, 2.0 * ready_timeout,
                                        hold=link is not None and link.hold, log_bus=firmware == "c")
    record.processes = [ProcessRecord("plant", argv=plant_argv),
                        ProcessRecord("firmware", argv=fw_argv) if fw_argv else
                        ProcessRecord("firmware", external=True, ended="not started by the bench")]
    procs = []
    logs = []
    try:
        if ns is not None:
            reaped = netns.remove_stale()   # namespaces of benches killed with SIGKILL before us
            if reaped:
                record.add_notes([f"removed {len(reaped)} namespace(s) left by killed runs: " + ", ".join(reaped)])
            ns.open()
            record.namespace = ns.name
        if where is not netns.BusNamespace.HOST:
            record.network_namespace = netns.namespace_id(ns.name if ns is not None else None)
        if link is not None:
            link.open()   # host side, before the relay sends to it
            link.start()
        if wiring is not None:
            relay = MavlinkRelay(ns.name if ns is not None else "/proc/self/ns/net", wiring.inner_port,
                                 wiring.relay_endpoints, host_sockets=netns.inherited_host_sockets()).start()
        listener = NodeListener(bus, ns)
        trace_path = out / "plant_trace.csv"
        t_start = time.monotonic()
        plant = spawn(plant_argv, "plant", out, ns, logs)
        procs.append(plant)
        try:
            record.node_ready = ready_record(*listener.wait_ready(plant, ready_timeout))
            if external:
                record.controller_ready = ready_record(*listener.wait_ready(plant, ready_timeout, node="firmware"))
        except RunError:
            record.processes[0].exit_code = plant.returncode
            if not external:
                record.processes[1].ended = "not started"
            raise
        finally:
            listener.close()
            listener = None
        fw = None
        if eeprom_job is not None:
            c_firmware.finish_eeprom(eeprom_job, params)
        if not external:
            fw = spawn(fw_argv, "firmware", out, ns, logs)
            procs.append(fw)
        budget = wall_budget if wall_budget is not None else wall_timeout(scenario, mode, speedup)
        ended, timed_out = supervise(plant, fw, trace_path, scenario.ticks, t_start, budget)
        record.wall_time_s = round(time.monotonic() - t_start, 3)
        for entry, p in zip(record.processes, procs):
            entry.exit_code = p.returncode
            entry.ended = ended[entry.name]
        if timed_out:
            raise RunError(f"the run did not finish within {budget:.0f} s of wall time (--wall-timeout)")
        if ended["plant"] == "exited" and plant.returncode != 0:
            raise RunError(f"the plant process failed with exit code {plant.returncode}; see plant.log")
        if fw is not None and ended["firmware"] == "exited" and fw.returncode != 0:
            raise RunError(f"the firmware process failed with exit code {fw.returncode}; see firmware.log")
        reached = last_tick(trace_path)
        if reached < scenario.ticks - 1:
            raise RunError(f"the plant trace ends at tick {reached}, before the scenario's last tick {scenario.ticks - 1}")
        for name in ended:
            if ended[name] != "exited":
                record.add_notes([f"the {name} process did not exit by itself at the end ({ended[name]})"])
    finally:
        if eeprom_job is not None and eeprom_job.poll() is None:
            eeprom_job.kill()
            eeprom_job.communicate()
        for entry, p in zip(record.processes, procs):
            how = stop_process(p)
            if entry.ended is UNRECORDED:
                entry.ended = how
            if entry.exit_code is UNRECORDED:
                entry.exit_code = p.returncode
        if listener is not None:
            listener.close()
        if relay is not None:
            relay.stop()
            record.mavlink["relay_counters"] = dict(relay.counters)
        if link is not None:
            link.stop()
            record.add_notes(link.annotate_events())
            record.audit = audit.trail(link.audit_texts, scenario.period, link.log, COMMANDS)
            if link.audit_not_kept:
                record.audit_not_kept = link.audit_not_kept
            record.firmware_events = link.log
            if not link.heard:
                record.add_notes(["no MAVLink message was heard from the firmware"])
            if link.errors:
                record.link_errors = (record.link_errors or []) + link.errors
        if ns is not None:
            ns.close()
        for fh in logs:
            fh.close()
        record.timing = read_timing(out)
        try:
            counters = firmware_link_counters((out / "firmware.log").read_text(encoding="utf-8", errors="replace"))
        except OSError:
            counters = None
        if counters is not None:
            if record.mavlink is None:
                record.mavlink = {}
            record.mavlink["firmware_link_counters"] = counters
    if link is not None and link.errors:
        raise RunError("firmware-side events failed: " + "; ".join(link.errors))
