"""scripts/vcan_vm.py without booting a VM: the initramfs it builds, the module order it
parses from `modprobe --show-depends`, the script PID 1 runs, and the exit status it
reports -- the last through its real command line with a stand-in for QEMU that plays
the VM's side of the protocol (console markers, status file)."""
from __future__ import annotations

import importlib.util
import os
import shlex
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "scripts" / "vcan_vm.py"
_spec = importlib.util.spec_from_file_location("vcan_vm", SCRIPT)
vcan_vm = importlib.util.module_from_spec(_spec)
sys.modules["vcan_vm"] = vcan_vm
_spec.loader.exec_module(vcan_vm)

KVER = "6.1.0-58-amd64"
M = f"/lib/modules/{KVER}/kernel"
# what `modprobe -S KVER --show-depends MOD` printed on Debian 12 for each module
SHOW_DEPENDS = {
    "virtio_pci": f"insmod {M}/drivers/virtio/virtio_ring.ko \ninsmod {M}/drivers/virtio/virtio.ko \n"
                  f"insmod {M}/drivers/virtio/virtio_pci_modern_dev.ko \n"
                  f"insmod {M}/drivers/virtio/virtio_pci_legacy_dev.ko \ninsmod {M}/drivers/virtio/virtio_pci.ko \n",
    "9pnet_virtio": f"insmod {M}/drivers/virtio/virtio_ring.ko \ninsmod {M}/drivers/virtio/virtio.ko \n"
                    f"insmod {M}/net/9p/9pnet.ko \ninsmod {M}/net/9p/9pnet_virtio.ko \n",
    "9p": f"insmod {M}/fs/netfs/netfs.ko \ninsmod {M}/fs/fscache/fscache.ko \ninsmod {M}/net/9p/9pnet.ko \n"
          f"insmod {M}/fs/9p/9p.ko \n",
    "can": f"insmod {M}/net/can/can.ko \n",
    "can_raw": f"insmod {M}/net/can/can.ko \ninsmod {M}/net/can/can-raw.ko \n",
    "vcan": f"builtin crc32c\ninsmod {M}/drivers/net/can/dev/can-dev.ko \ninsmod {M}/drivers/net/can/vcan.ko.xz \n",
}
# the order the issue measured for virtio_pci 9pnet_virtio 9p
ISSUE_ORDER = ["virtio_ring", "virtio", "virtio_pci_modern_dev", "virtio_pci_legacy_dev", "virtio_pci", "9pnet",
               "9pnet_virtio", "netfs", "fscache", "9p"]


def _stem(p) -> str:
    return Path(p).name.split(".ko")[0]


def test_module_order_follows_show_depends_each_module_once():
    order = vcan_vm.module_order(KVER, vcan_vm.INITRAMFS_MODULES, lambda k, m: SHOW_DEPENDS[m])
    assert [_stem(p) for p in order] == ISSUE_ORDER + ["can", "can-raw", "can-dev", "vcan"]
    assert vcan_vm.parse_show_depends("builtin virtio\nbuiltin 9p\n") == []
    with pytest.raises(vcan_vm.VcanVmError, match="unexpected `modprobe --show-depends` line"):
        vcan_vm.parse_show_depends("modprobe: FATAL: Module vcan not found\n")


def test_initramfs_file_list_and_its_init():
    order = vcan_vm.module_order(KVER, vcan_vm.INITRAMFS_MODULES, lambda k, m: SHOW_DEPENDS[m])
    files = vcan_vm.initramfs_files(Path("/bin/busybox"), order)
    assert files["bin/busybox"] == Path("/bin/busybox")
    for d in ("bin", "dev", "proc", "sys", "newroot", "lib", f"lib/modules/{KVER}/kernel/fs/9p"):
        assert files[d] is None, d  # directories
    # every module at its own path (a compressed one stored decompressed), every parent a directory
    assert files[f"lib/modules/{KVER}/kernel/drivers/net/can/vcan.ko"] == Path(f"{M}/drivers/net/can/vcan.ko.xz")
    for arc, src in files.items():
        if isinstance(src, Path) and arc != "bin/busybox":
            assert arc.endswith(".ko") and files["/".join(arc.split("/")[:-1])] is None
    init = files["init"]
    assert "for d in proc sys dev; do mount --move" in init
    inserted = [_stem(line.split()[1]) for line in init.splitlines() if line.startswith("insmod ")]
    assert inserted == [_stem(p) for p in order]
    steps = ["mount -t devtmpfs", "insmod", "mount -t 9p -o trans=virtio", "mount --move /$d /newroot/$d",
             "exec switch_root /newroot /bin/sh"]
    at = [init.index(s) for s in steps]
    assert at == sorted(at), "initramfs /init steps out of order"


@pytest.mark.skipif(not shutil.which("cpio"), reason="cpio (Debian package cpio) builds the initramfs archive")
def test_build_initramfs_archives_the_list_and_rebuilds_only_on_change(tmp_path):
    mods = tmp_path / "lib" / "modules" / KVER
    fake = {}
    for mod, text in SHOW_DEPENDS.items():
        lines = []
        for line in text.splitlines():
            if line.startswith("insmod "):
                path = mods / line.split()[1].split(f"/lib/modules/{KVER}/", 1)[1]
                path.parent.mkdir(parents=True, exist_ok=True)
                if path.suffix == ".xz":
                    import lzma
                    path.write_bytes(lzma.compress(b"module " + path.name.encode()))
                else:
                    path.write_bytes(b"module " + path.name.encode())
                line = f"insmod {path} "
            lines.append(line)
        fake[mod] = "\n".join(lines) + "\n"
    busybox = tmp_path / "busybox"
    busybox.write_bytes(b"\x7fELF-not-really")
    kernel = vcan_vm.Kernel(KVER, tmp_path / "vmlinuz", mods)
    out = vcan_vm.build_initramfs(tmp_path / "build", kernel, busybox, show_depends=lambda k, m: fake[m])
    listed = subprocess.run(["cpio", "-t", "--quiet"], stdin=open(out, "rb"), capture_output=True, text=True,
                            check=True).stdout.split()
    vcan_arc = str(mods / "kernel/drivers/net/can/vcan.ko").lstrip("/")
    for name in ("init", "bin/busybox", "newroot", "proc", vcan_arc):
        assert name in listed, (name, listed)
    extract = tmp_path / "x"
    extract.mkdir()
    subprocess.run(["cpio", "-id", "--quiet", "init", vcan_arc], cwd=extract, stdin=open(out, "rb"), check=True)
    assert (extract / vcan_arc).read_bytes() == b"module vcan.ko.xz"  # decompressed for busybox insmod
    assert os.access(extract / "init", os.X_OK)
    mtime = out.stat().st_mtime_ns
    assert vcan_vm.build_initramfs(tmp_path / "build", kernel, busybox, show_depends=lambda k, m: fake[m]) == out
    assert out.stat().st_mtime_ns == mtime  # unchanged inputs: not rebuilt
    time.sleep(0.01)
    busybox.write_bytes(b"\x7fELF-another")
    vcan_vm.build_initramfs(tmp_path / "build", kernel, busybox, show_depends=lambda k, m: fake[m])
    assert out.stat().st_mtime_ns != mtime


def test_vm_environment_keeps_what_matters_and_marks_the_vm():
    host = {"PATH": "/usr/bin:/bin", "HOME": "/home/u", "CI": "1", "PYTEST_ADDOPTS": "-x", "HIL_X": "y",
            "SSH_AUTH_SOCK": "/tmp/agent", "TMPDIR": "/tmp/t", "TEST_SOCKETCAN": "can0"}
    env = vcan_vm.vm_env(host, ROOT, {"EXTRA": "1"})
    assert env["PATH"].split(":")[0] == str(ROOT / ".venv" / "bin") or not (ROOT / ".venv" / "bin").is_dir()
    assert env["PATH"].endswith("/usr/bin:/bin")
    assert env["TEST_SOCKETCAN"] == "vcan0" and env["HIL_IN_VM"] == "1"
    assert env["HOME"] == "/home/u" and env["CI"] == "1" and env["PYTEST_ADDOPTS"] == "-x" and env["HIL_X"] == "y"
    assert env["EXTRA"] == "1" and env["PYTHONUNBUFFERED"] == "1" and env["TERM"] == "dumb"
    assert "SSH_AUTH_SOCK" not in env and "TMPDIR" not in env  # /tmp in the VM is its own tmpfs


def test_run_init_script_sets_up_vcan_then_runs_cmd_and_writes_its_status(tmp_path):
    status = tmp_path / "status"
    cmd = [".venv/bin/python", "-c", "print('it''s \"quoted\" $HOME')"]
    text = vcan_vm.run_init_script(cmd, {"TEST_SOCKETCAN": "vcan0", "HIL_IN_VM": "1"}, Path("/proj ect"), status,
                                   "abc123")
    steps = ["mount -t tmpfs -o mode=1777 tmpfs /tmp", "ip link set lo up", "modprobe",
             "ip link add dev vcan0 type vcan", "ip link set up vcan0", "cd '/proj ect'", "say started", "env -i", f"> {status}.tmp", "say \"exit:$rc\""]
    at = [text.index(s) for s in steps]
    assert at == sorted(at), "PID 1 steps out of order"
    assert text.rstrip().endswith("\noff") and "busybox poweroff -f" in text
    # not a tty on the host: CMD's output goes through a pipe, its status comes back through a file
    run_line = next(line for line in text.splitlines() if line.startswith("{ env -i "))
    assert run_line.endswith("; echo $? > /run/vcan-vm.rc; } | cat") and "rc=$(cat /run/vcan-vm.rc)" in text
    argv = shlex.split(run_line[2:].split("</dev/null")[0])
    assert argv == ["env", "-i", "TEST_SOCKETCAN=vcan0", "HIL_IN_VM=1", *cmd]
    tty_text = vcan_vm.run_init_script(cmd, {}, Path("/p"), status, "abc123", tty=True)
    assert "| cat" not in tty_text and "</dev/null 2>&1\nrc=$?\n" in tty_text
    subprocess.run(["sh", "-n", "-c", tty_text], check=True)
    for mod in ("can", "can_raw", "vcan"):
        assert mod in text
    # dash parses it (the host's /bin/sh runs it as PID 1)
    subprocess.run(["sh", "-n", "-c", text], check=True)


@pytest.mark.parametrize("status, started, timed_out, fail, code, words", [
    ("exit 0\n", True, "", "", 0, ""),
    ("exit 1\n", True, "", "", 1, ""),
    ("exit 5\n", True, "", "", 5, ""),  # pytest: nothing collected -- passed on as 5, a failure
    ("exit 130\n", True, "", "", 130, ""),
    (None, True, "", "", 2, "stopped while CMD was running"),
    (None, False, "", "", 2, "CMD never ran"),
    (None, False, "", "initramfs: mount the host root over 9p", 2, "failed before CMD ran"),
    ("setup-failed: modprobe vcan\n", False, "", "modprobe vcan", 2, "could not set up vcan0: modprobe vcan"),
    ("exit 0\n", True, "timed out after 9 s (--timeout) while CMD was running", "", 2, "timed out"),
    ("exit zero\n", True, "", "", 2, "unreadable exit status"),
])
def test_resolve_exit_never_reports_success_it_did_not_see(status, started, timed_out, fail, code, words):
    got, msg = vcan_vm.resolve_exit(status, started, 0, timed_out, fail)
    assert got == code
    assert (words in msg) if words else msg == ""


def test_console_filter_shows_cmd_output_only_and_finds_split_markers():
    shown = []
    f = vcan_vm.ConsoleFilter("r1", shown.append)
    stream = ("SeaBIOS\r\n[ 0.1] Linux\r\n@@vcan-vm:r1:sta", "rted\r\nhello ", "world\r\n@@vcan-vm:other:exit:0\r\n",
              "no newline@@vcan-vm:r1:exit:3\r\n[ 9.0] reboot: Power down\r\n")
    for chunk in stream:
        f.feed(chunk)
    f.close()
    assert "".join(shown) == "hello world\n@@vcan-vm:other:exit:0\nno newline\n"
    assert f.started and f.events == ["started", "exit:3"]


def test_neither_path_message_names_problem_and_fix():
    msg = vcan_vm.neither_message(vcan_vm.NativeProbe(False, "the kernel has no AF_CAN (errno 97)"),
                                  [("qemu-system-x86_64", "qemu-system-x86"), ("a static busybox", "busybox-static")],
                                  "not root (apt-get needs root)")
    assert "\n" not in msg
    assert msg.startswith("neither a native vcan0 (the kernel has no AF_CAN (errno 97)) nor the vcan VM is possible")
    assert "apt-get install -y --no-install-recommends qemu-system-x86 busybox-static" in msg
    assert "not root" in msg and "ip link add dev vcan0 type vcan" in msg


# ---------------------------------------------------------------- through the command line

FAKE_QEMU = textwrap.dedent("""\
    #!{python}
    # Plays the VM's side: boot chatter, markers on the console, the status file; mode from FAKE_QEMU_MODE.
    import os, sys, time
    from pathlib import Path
    append = sys.argv[sys.argv.index("-append") + 1].split()
    opt = dict(a.split("=", 1) for a in append if "=" in a)
    run_dir = Path(opt["vcanvm_init"]).parent
    mark = "@@vcan-vm:" + opt["vcanvm_run"] + ":"
    Path(os.environ["FAKE_QEMU_PIDFILE"]).write_text(str(os.getpid()))
    mode = os.environ["FAKE_QEMU_MODE"]
    out = sys.stdout
    out.write("SeaBIOS (fake)\\r\\n[    0.000000] Linux version fake\\r\\n"); out.flush()
    if mode == "boot-crash":
        out.write("[    1.0] Kernel panic - not syncing\\r\\n"); sys.exit(0)
    if mode == "boot-hang":
        time.sleep(60)
    out.write(mark + "started\\r\\n"); out.write("output of CMD\\r\\n"); out.flush()
    if mode == "run-hang":
        time.sleep(60)
    if mode == "run-crash":
        out.write("[    5.0] Out of memory: Killed process\\r\\n"); sys.exit(0)
    (run_dir / "status").write_text("exit 7\\n")
    out.write(mark + "exit:7\\r\\n[    6.0] reboot: Power down\\r\\n")
""")


def _fake_run(tmp_path, mode: str, *extra: str, cmd=("true",)) -> tuple[subprocess.CompletedProcess, int]:
    fake = tmp_path / "fake-qemu"
    fake.write_text(FAKE_QEMU.format(python=sys.executable))
    fake.chmod(0o755)
    (tmp_path / "vmlinuz-9.9.9").write_bytes(b"kernel")
    (tmp_path / "initrd").write_bytes(b"initrd")
    pidfile = tmp_path / "qemu.pid"
    env = dict(os.environ, FAKE_QEMU_MODE=mode, FAKE_QEMU_PIDFILE=str(pidfile))
    argv = [sys.executable, str(SCRIPT), "run", "--vm", "--no-install", "--qemu", str(fake),
            "--kernel", str(tmp_path / "vmlinuz-9.9.9"), "--initrd", str(tmp_path / "initrd"),
            "--build-dir", str(tmp_path / "build"), *extra, "--", *cmd]
    done = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=60)
    pid = int(pidfile.read_text()) if pidfile.exists() else 0
    assert not list((tmp_path / "build").glob("run-*")), "per-run files left behind"
    return done, pid


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_cli_passes_cmd_exit_status_and_output_through(tmp_path):
    done, _ = _fake_run(tmp_path, "ok", cmd=("sh", "-c", "exit 7"))
    assert done.returncode == 7, done.stderr
    assert done.stdout == "output of CMD\n"  # no boot or power-off chatter, no markers
    assert "vcan_vm: path: VM with kernel 9.9.9" in done.stderr
    assert "VM booted in" in done.stderr and "exit status 7" in done.stderr
    assert "sh -c 'exit 7'" in done.stderr


@pytest.mark.parametrize("mode, extra, words", [
    ("boot-crash", (), "CMD never ran: the VM stopped during boot"),
    ("run-crash", (), "the VM stopped while CMD was running"),
    ("boot-hang", ("--boot-timeout", "1.5"), "CMD never ran: the VM did not finish booting within 1.5 s"),
    ("run-hang", ("--timeout", "2"), "timed out after 2 s (--timeout) while CMD was running"),
])
def test_cli_is_not_fooled_when_cmd_did_not_finish(tmp_path, mode, extra, words):
    done, pid = _fake_run(tmp_path, mode, *extra)
    assert done.returncode == 2, done.stderr
    errors = [line for line in done.stderr.splitlines() if line.startswith("vcan_vm: error:")]
    assert len(errors) == 1 and words in errors[0], done.stderr
    assert pid and _gone(pid), "QEMU left running"
    console = tmp_path / "build" / "console.log"
    assert f"see {console}" in errors[0] and "Linux version fake" in console.read_text()


def test_cli_fails_loudly_when_neither_native_vcan_nor_the_vm_is_possible(tmp_path):
    marker = tmp_path / "cmd-ran"
    done = subprocess.run([sys.executable, str(SCRIPT), "run", "--vm", "--no-install", "--qemu",
                           str(tmp_path / "no-such-qemu"), "--build-dir", str(tmp_path / "build"),
                           "--", "touch", str(marker)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("vcan_vm: error: neither a native vcan0 (--vm given) nor the vcan VM is possible: "
                               "the VM needs qemu-system-x86_64")
    assert "fix: as root run `apt-get install -y --no-install-recommends qemu-system-x86" in lines[0]
    assert not marker.exists()
    done = subprocess.run([sys.executable, str(SCRIPT), "run", "--vm", "--kernel", str(tmp_path / "nope"), "--",
                           "true"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "--kernel" in done.stderr and "no such file" in done.stderr


def test_native_path_passes_exit_status_and_enforces_the_timeout():
    probe = vcan_vm.NativeProbe(True)
    assert vcan_vm.run_native(["sh", "-c", "exit 5"], probe, timeout=30).code == 5
    assert vcan_vm.run_native(["sh", "-c", "kill -TERM $$"], probe, timeout=30).code == 128 + 15
    res = vcan_vm.run_native(["sleep", "30"], probe, timeout=0.5)
    assert res.code == 2 and "timed out" in res.error
    res = vcan_vm.run_native(["no-such-command-xyz"], probe, timeout=5)
    assert res.code == 2 and "cannot start no-such-command-xyz" in res.error
