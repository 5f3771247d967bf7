#!/usr/bin/env python3
"""Run a command with a real kernel SocketCAN `vcan0` up: natively, or in a throwaway QEMU VM.

    scripts/vcan_vm.py run [--timeout S] [--mem MB] [options] -- CMD ARGS...

CMD runs in the project root with TEST_SOCKETCAN=vcan0; its output is
streamed and its exit status is this script's exit status.

Native path: `vcan0` exists here, or can be created (root, the `vcan`
module, AF_CAN): `modprobe vcan; ip link add dev vcan0 type vcan; ip link
set up vcan0` (deleted again afterwards when this script created it).

VM path (a kernel without CAN, e.g. errno 97 on AF_CAN): Debian's own kernel
(linux-image-amd64, CAN as modules) boots under QEMU/TCG with a small
initramfs (busybox-static plus the virtio and 9p modules, inserted in the
order `modprobe --show-depends` gives). It mounts the host's root over 9p,
moves /proc /sys /dev into it and switch_roots into a generated script on
the host filesystem (PID 1 of the VM), which loads can, can_raw and vcan,
creates vcan0, brings up loopback, runs CMD (env: PATH with the venv, HOME,
CI, TEST_SOCKETCAN=vcan0, HIL_IN_VM=1), writes CMD's exit status to a file
the host reads, and powers off. /tmp, /run and /dev/shm in the VM are the
VM's own tmpfs (thrown away); everything else is the host's filesystem.
Missing Debian packages are installed with apt-get (root). Artefacts live
in build/vcan-vm/; the per-run files are removed afterwards.

Exit status: CMD's; 2 with one line naming the problem and the fix when
neither path is possible, the VM fails to boot, CMD never ran, or the
timeout expires (the VM is killed). KVM is not used: on a nested host a KVM
guest hangs, TCG works (CMD runs several times slower than natively).
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import errno
import json
import os
import re
import secrets
import select
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BUILD_DIR = ROOT / "build" / "vcan-vm"
IFACE = "vcan0"
PACKAGES = ("qemu-system-x86", "linux-image-amd64", "busybox-static", "can-utils", "kmod", "cpio")
# inserted by the initramfs: the host root over virtio-9p, then CAN (faster from RAM than over 9p)
CAN_MODULES = ("can", "can_raw", "vcan")
INITRAMFS_MODULES = ("virtio_pci", "9pnet_virtio", "9p", *CAN_MODULES)
MARK = "@@vcan-vm"
EXIT_ERROR = 2
DEFAULT_TIMEOUT = 1500.0
DEFAULT_BOOT_TIMEOUT = 300.0
DEFAULT_MEM = 3072
# environment passed into the VM: these names, and every name with one of these prefixes
ENV_NAMES = ("HOME", "LANG", "LANGUAGE", "CI", "VIRTUAL_ENV", "PY_COLORS", "NO_COLOR", "FORCE_COLOR", "USER",
             "LOGNAME", "TZ")
ENV_PREFIXES = ("LC_", "TEST_", "HIL_", "PYTEST_", "PYTHON", "GOVERNOR_")
INITRAMFS_VERSION = 3  # bump when the initramfs layout or its /init changes


class VcanVmError(Exception):
    """A problem this script cannot work around: one line naming it and the fix (exit 2)."""


def log(msg: str) -> None:
    print(f"vcan_vm: {msg}", file=sys.stderr, flush=True)


# ---------------------------------------------------------------- native path

@dataclasses.dataclass
class NativeProbe:
    ok: bool
    reason: str = ""  # why not, when not ok
    created: bool = False  # this script created vcan0 (delete it afterwards)


def af_can_bind(iface: str = IFACE) -> str:
    """'' when a raw CAN socket binds to `iface`, else why not."""
    if not hasattr(socket, "AF_CAN"):
        return "this Python has no socket.AF_CAN"
    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    except OSError as exc:
        if exc.errno == errno.EAFNOSUPPORT:
            return f"the kernel has no AF_CAN (errno {exc.errno})"
        return f"AF_CAN socket: {exc}"
    try:
        s.bind((iface,))
    except OSError as exc:
        return f"AF_CAN bind to {iface}: {exc.strerror or exc}"
    finally:
        s.close()
    return ""


def _is_up(iface: str) -> bool:
    try:
        return bool(int(Path(f"/sys/class/net/{iface}/flags").read_text(), 16) & 0x1)  # IFF_UP
    except (OSError, ValueError):
        return False


def _try(argv: list[str]) -> str:
    """'' when `argv` ran and succeeded, else why not."""
    try:
        done = subprocess.run(argv, capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"{' '.join(argv)}: {exc}"
    return "" if done.returncode == 0 else f"{' '.join(argv)}: {done.stderr.strip() or f'exit {done.returncode}'}"


def probe_native(iface: str = IFACE, try_create: bool = True) -> NativeProbe:
    """Is a real `iface` usable here (up), creating it or bringing it up (root) when the kernel can?"""
    why = af_can_bind(iface)
    root = os.geteuid() == 0
    if not why:
        if _is_up(iface):
            return NativeProbe(True)
        err = _try(["ip", "link", "set", "up", iface]) if root else f"{iface} is down (not root: cannot bring it up)"
        return NativeProbe(True) if not err and _is_up(iface) else NativeProbe(
            False, f"{iface} is down ({err}); fix: ip link set up {iface}")
    if not try_create or not root or Path(f"/sys/class/net/{iface}").exists():
        return NativeProbe(False, why)
    for mod in CAN_MODULES:
        err = _try(["modprobe", mod])
        if err:
            return NativeProbe(False, f"{why}; {err}")
    err = _try(["ip", "link", "add", "dev", iface, "type", "vcan"])
    if err:
        return NativeProbe(False, f"{why}; {err}")
    err = _try(["ip", "link", "set", "up", iface]) or af_can_bind(iface)
    if err:
        _try(["ip", "link", "delete", iface])  # ours: leave nothing behind
        return NativeProbe(False, f"{why}; {err}")
    return NativeProbe(True, created=True)


# ---------------------------------------------------------------- VM requirements

@dataclasses.dataclass
class Kernel:
    version: str
    image: Path
    modules: Path  # /lib/modules/VERSION


def find_kernel(boot: Path = Path("/boot"), modules_root: Path = Path("/lib/modules")) -> Kernel | None:
    """The newest /boot/vmlinuz-VER whose modules include vcan and 9p."""
    found = []
    for image in boot.glob("vmlinuz-*"):
        ver = image.name[len("vmlinuz-"):]
        mods = modules_root / ver
        if (mods / "modules.dep").exists() and _has_module(mods, "vcan") and _has_module(mods, "9p"):
            found.append(Kernel(ver, image, mods))
    found.sort(key=lambda k: [int(p) if p.isdigit() else p for p in re.split(r"[.-]", k.version)], reverse=True)
    return found[0] if found else None


def _has_module(mods: Path, name: str) -> bool:
    dep = (mods / "modules.dep").read_text(errors="replace")
    return re.search(rf"(^|/){re.escape(name)}\.ko(\.[a-z]+)?:", dep, re.M) is not None


def elf_is_static(path: Path) -> bool:
    """True when `path` is an ELF executable without a program interpreter (PT_INTERP)."""
    try:
        data = path.read_bytes()[:1 << 16]
    except OSError:
        return False
    if data[:4] != b"\x7fELF" or data[4] != 2:  # 64-bit only (the VM is x86-64)
        return False
    end = "<" if data[5] == 1 else ">"
    phoff = int.from_bytes(data[0x20:0x28], "little" if end == "<" else "big")
    phentsize = int.from_bytes(data[0x36:0x38], "little" if end == "<" else "big")
    phnum = int.from_bytes(data[0x38:0x3a], "little" if end == "<" else "big")
    for i in range(phnum):
        off = phoff + i * phentsize
        if int.from_bytes(data[off:off + 4], "little" if end == "<" else "big") == 3:  # PT_INTERP
            return False
    return True


def find_busybox() -> Path | None:
    for cand in (Path("/bin/busybox"), Path("/usr/bin/busybox")):
        if cand.exists() and elf_is_static(cand):
            return cand
    return None


@dataclasses.dataclass
class VmTools:
    qemu: str | None
    kernel: Kernel | None
    busybox: Path | None
    modprobe: str | None
    cpio: str | None
    cansend: str | None

    def missing(self) -> list[tuple[str, str]]:
        """(what, Debian package) for each missing piece."""
        out = []
        if not self.qemu:
            out.append(("qemu-system-x86_64", "qemu-system-x86"))
        if not self.kernel:
            out.append(("a kernel image with CAN and 9p modules (/boot/vmlinuz-*)", "linux-image-amd64"))
        if not self.busybox:
            out.append(("a static busybox", "busybox-static"))
        if not self.modprobe:
            out.append(("modprobe", "kmod"))
        if not self.cpio:
            out.append(("cpio", "cpio"))
        if not self.cansend:
            out.append(("cansend/candump", "can-utils"))
        return out


def find_vm_tools(qemu: str = "qemu-system-x86_64", kernel_image: Path | None = None) -> VmTools:
    kernel = None
    if kernel_image is not None:
        ver = kernel_image.name.split("vmlinuz-", 1)[-1]
        kernel = Kernel(ver, kernel_image, Path("/lib/modules") / ver) if kernel_image.exists() else None
    else:
        kernel = find_kernel()
    return VmTools(qemu=shutil.which(qemu), kernel=kernel, busybox=find_busybox(),
                   modprobe=shutil.which("modprobe") or next((p for p in ("/sbin/modprobe", "/usr/sbin/modprobe")
                                                               if os.access(p, os.X_OK)), None),
                   cpio=shutil.which("cpio"), cansend=shutil.which("cansend"))


def _hard_missing(tools: VmTools, initrd: Path | None) -> list[tuple[str, str]]:
    """What the VM cannot boot without (a given initramfs needs no busybox, modprobe or cpio here)."""
    skip = {"can-utils"} | ({"busybox-static", "kmod", "cpio"} if initrd is not None else set())
    return [(w, p) for w, p in tools.missing() if p not in skip]


def apt_install(packages: Sequence[str]) -> str:
    """'' when `apt-get install` of `packages` worked, else why not."""
    if os.geteuid() != 0:
        return "not root (apt-get needs root)"
    if not shutil.which("apt-get"):
        return "no apt-get (not a Debian/Ubuntu system)"
    log(f"installing Debian packages: {' '.join(packages)} (apt-get, about 3 minutes)")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for argv in (["apt-get", "update"], ["apt-get", "install", "-y", "--no-install-recommends", *packages]):
        done = subprocess.run(argv, env=env, stdout=sys.stderr, stderr=sys.stderr)
        if done.returncode != 0:
            return f"{' '.join(argv[:2])} failed (exit {done.returncode})"
    return ""


def neither_message(native: NativeProbe, missing: Sequence[tuple[str, str]], install_error: str) -> str:
    """The one line for 'no native vcan0 and no VM'."""
    what = ", ".join(w for w, _ in missing)
    pkgs = " ".join(dict.fromkeys(p for _, p in missing))
    why_vm = f"the VM needs {what}" + (f" and they could not be installed ({install_error})" if install_error else "")
    return (f"neither a native {IFACE} ({native.reason}) nor the vcan VM is possible: {why_vm}; fix: as root run "
            f"`apt-get install -y --no-install-recommends {pkgs}`, or give this machine a kernel with CAN "
            f"(`modprobe vcan; ip link add dev {IFACE} type vcan; ip link set up {IFACE}`)")


# ---------------------------------------------------------------- initramfs

def parse_show_depends(text: str) -> list[Path]:
    """Module files to insert, in order, from `modprobe --show-depends` output (builtins skipped)."""
    out = []
    for line in text.splitlines():
        parts = line.split()
        if not parts or parts[0] == "builtin":
            continue
        if parts[0] != "insmod" or len(parts) < 2:
            raise VcanVmError(f"unexpected `modprobe --show-depends` line {line!r}; fix: install kmod")
        out.append(Path(parts[1]))
    return out


def module_order(kver: str, modules: Iterable[str], show_depends: Callable[[str, str], str] | None = None
                 ) -> list[Path]:
    """Every module file `modules` need, dependencies first, each once."""
    show_depends = show_depends or _modprobe_show_depends
    order: list[Path] = []
    for mod in modules:
        for path in parse_show_depends(show_depends(kver, mod)):
            if path not in order:
                order.append(path)
    return order


def _modprobe_show_depends(kver: str, mod: str) -> str:
    # one module per call: further names would be taken as module parameters
    done = subprocess.run(["modprobe", "-S", kver, "--show-depends", mod], capture_output=True, text=True)
    if done.returncode != 0:
        raise VcanVmError(f"modprobe -S {kver} --show-depends {mod}: {done.stderr.strip()}; "
                          f"fix: apt-get install --reinstall linux-image-amd64")
    return done.stdout


def initramfs_init(module_files: Sequence[str]) -> str:
    """/init of the initramfs (busybox sh): modules, host root over 9p, switch_root into the run's script."""
    inserts = "\n".join(f"insmod {shlex.quote(m)} || fail 'insmod {Path(m).name}'" for m in module_files)
    return f"""#!/bin/busybox sh
# initramfs of scripts/vcan_vm.py: virtio + 9p modules, the host root over 9p, switch_root into the run's init
/bin/busybox --install -s /bin
export PATH=/bin
mkdir -p /proc /sys /dev /newroot
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
RUN_INIT=; RUN_ID=
for arg in $(cat /proc/cmdline); do
  case "$arg" in vcanvm_init=*) RUN_INIT="${{arg#vcanvm_init=}}";; vcanvm_run=*) RUN_ID="${{arg#vcanvm_run=}}";; esac
done
fail() {{ echo "{MARK}:$RUN_ID:fail:initramfs: $*"; poweroff -f; sleep 30; }}
{inserts}
mount -t 9p -o trans=virtio,version=9p2000.L,msize=512000,cache=loose host /newroot ||
  fail 'mount the host root over 9p'
[ -f "/newroot$RUN_INIT" ] || fail "no run script $RUN_INIT on the host root"
for d in proc sys dev; do mount --move /$d /newroot/$d || fail "mount --move /$d /newroot/$d"; done
exec switch_root /newroot /bin/sh "$RUN_INIT"
"""


def initramfs_files(busybox: Path, module_files: Sequence[Path]) -> dict[str, Path | str | None]:
    """Archive path -> source file (Path), file text (str) or None (a directory)."""
    files: dict[str, Path | str | None] = {}

    def add_dirs(path: str) -> None:
        parts = path.split("/")[:-1]
        for i in range(1, len(parts) + 1):
            files.setdefault("/".join(parts[:i]), None)

    for d in ("bin", "dev", "proc", "sys", "newroot"):
        files[d] = None
    files["bin/busybox"] = busybox
    for mod in module_files:
        arc = str(mod).lstrip("/")
        if arc.endswith((".ko.xz", ".ko.zst", ".ko.gz")):
            arc = arc.rsplit(".", 1)[0]  # inserted decompressed (busybox insmod reads plain .ko)
        add_dirs(arc)
        files[arc] = mod
    files["init"] = initramfs_init(["/" + a for a, s in files.items() if isinstance(s, Path) and a.endswith(".ko")])
    return dict(sorted(files.items()))


def _module_bytes(src: Path) -> bytes:
    if src.suffix == ".xz":
        import lzma
        return lzma.decompress(src.read_bytes())
    if src.suffix == ".gz":
        import gzip
        return gzip.decompress(src.read_bytes())
    if src.suffix == ".zst":
        if not shutil.which("zstd"):
            raise VcanVmError(f"{src} is zstd-compressed; fix: apt-get install zstd")
        return subprocess.run(["zstd", "-dc", str(src)], check=True, capture_output=True).stdout
    return src.read_bytes()


def _decompress_payload(blob: bytes) -> bytes | None:
    """The ELF vmlinux inside a bzImage (xz or gzip payload; the kernel's own extract-vmlinux does this)."""
    import lzma
    import zlib
    for magic, make in ((b"\xfd7zXZ\x00", lambda: lzma.LZMADecompressor(format=lzma.FORMAT_XZ)),
                        (b"\x1f\x8b\x08", lambda: zlib.decompressobj(16 + zlib.MAX_WBITS))):
        start = blob.find(magic)
        while start >= 0:
            try:
                data = make().decompress(blob[start:])
            except (lzma.LZMAError, zlib.error, EOFError):
                data = b""
            if data[:4] == b"\x7fELF":
                return data
            start = blob.find(magic, start + 1)
    return None


def boot_image(build_dir: Path, kernel: Kernel) -> Path:
    """What QEMU boots: the kernel's ELF vmlinux when it has PVH entry (CONFIG_PVH), else the bzImage.

    Under TCG, the bzImage's own decompressor takes ~10 s of every boot; QEMU boots
    the decompressed ELF directly through its PVH note. Cached in build_dir/KVER/."""
    with open(kernel.image, "rb") as f:
        if f.read(4) == b"\x7fELF":
            return kernel.image
    config = Path("/boot") / f"config-{kernel.version}"
    if not config.exists() or "\nCONFIG_PVH=y\n" not in config.read_text(errors="replace"):
        return kernel.image
    out = build_dir / kernel.version / "vmlinux"
    st = kernel.image.stat()
    key = f"{kernel.image} {st.st_size} {st.st_mtime_ns}"
    stamp = out.with_suffix(".key")
    if out.exists() and stamp.exists() and stamp.read_text() == key:
        return out
    elf = _decompress_payload(kernel.image.read_bytes())
    if elf is None:
        log(f"could not decompress {kernel.image}; booting it as it is (about 10 s slower under TCG)")
        return kernel.image
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f"{out.name}.tmp-{os.getpid()}")
    tmp.write_bytes(elf)
    tmp.replace(out)
    stamp.write_text(key)
    return out


def build_initramfs(build_dir: Path, kernel: Kernel, busybox: Path, cpio: str = "cpio",
                    show_depends: Callable[[str, str], str] | None = None) -> Path:
    """build_dir/KVER/initramfs.cpio (rebuilt only when its inputs changed)."""
    out_dir = build_dir / kernel.version
    out = out_dir / "initramfs.cpio"
    modules = module_order(kernel.version, INITRAMFS_MODULES, show_depends)
    files = initramfs_files(busybox, modules)
    key = json.dumps({"v": INITRAMFS_VERSION, "files": {a: (str(s), s.stat().st_mtime_ns) if isinstance(s, Path)
                                                        else s for a, s in files.items()}}, sort_keys=True)
    stamp = out_dir / "initramfs.key"
    if out.exists() and stamp.exists() and stamp.read_text() == key:
        return out
    stage = out_dir / f"stage-{os.getpid()}"  # per process: two runs may build at once
    shutil.rmtree(stage, ignore_errors=True)
    stage.mkdir(parents=True)
    for arc, src in files.items():
        dst = stage / arc
        if src is None:
            dst.mkdir(parents=True, exist_ok=True)
        elif isinstance(src, str):
            dst.write_text(src)
            dst.chmod(0o755)
        else:
            dst.write_bytes(src.read_bytes() if arc == "bin/busybox" else _module_bytes(src))
            dst.chmod(0o755 if arc == "bin/busybox" else 0o644)
    if os.geteuid() == 0:  # the kernel's built-in initramfs has one too; this one is for kernels without
        with contextlib.suppress(OSError):
            os.mknod(stage / "dev" / "console", 0o600 | 0o020000, os.makedev(5, 1))
    names = ["."] + sorted(str(p.relative_to(stage)) for p in stage.rglob("*"))
    tmp = out.with_name(f"{out.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as f:
        done = subprocess.run([cpio, "--quiet", "-o", "-H", "newc", "-R", "0:0"], cwd=stage,
                              input="\n".join(names).encode() + b"\n", stdout=f, stderr=subprocess.PIPE)
    if done.returncode != 0:
        raise VcanVmError(f"cpio failed building {out}: {done.stderr.decode().strip()}; fix: apt-get install cpio")
    tmp.replace(out)
    stamp.write_text(key)
    shutil.rmtree(stage, ignore_errors=True)
    return out


# ---------------------------------------------------------------- the run inside the VM

def vm_env(host_env: dict[str, str], root: Path = ROOT, extra: dict[str, str] | None = None,
           tty: bool = False, columns: int = 0) -> dict[str, str]:
    """The environment CMD gets in the VM (the parts of the host's that matter, plus the vcan ones)."""
    env = {k: v for k, v in host_env.items() if k in ENV_NAMES or k.startswith(ENV_PREFIXES)}
    venv_bin = root / ".venv" / "bin"
    path = host_env.get("PATH", "/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin")
    if venv_bin.is_dir() and str(venv_bin) not in path.split(":"):
        path = f"{venv_bin}:{path}"
    env["PATH"] = path
    env.setdefault("HOME", "/root")
    env["TEST_SOCKETCAN"] = IFACE
    env["HIL_IN_VM"] = "1"
    env["TERM"] = host_env.get("TERM", "xterm") if tty else "dumb"
    if not tty:  # CMD writes to a pipe in the VM: stream Python's output all the same
        env.setdefault("PYTHONUNBUFFERED", "1")
    if columns:
        env["COLUMNS"] = str(columns)
    env.update(extra or {})
    return dict(sorted(env.items()))


def run_init_script(cmd: Sequence[str], env: dict[str, str], workdir: Path, status_file: Path, run_id: str,
                    tty: bool = False) -> str:
    """PID 1 of the VM after switch_root (the host's /bin/sh): vcan0 up, CMD, its status to `status_file`."""
    q = shlex.quote
    env_args = " ".join(q(f"{k}={v}") for k, v in env.items())
    mods = " ".join(CAN_MODULES)
    run = f"env -i {env_args} {' '.join(q(c) for c in cmd)} </dev/null 2>&1"
    if tty:
        run += "\nrc=$?"
    else:  # CMD's output is a pipe, not the console tty: no progress redrawing, no colours in a log
        run = f"{{ {run}; echo $? > /run/vcan-vm.rc; }} | cat\nrc=$(cat /run/vcan-vm.rc)"
    return f"""#!/bin/sh
# PID 1 of the vcan VM for one `scripts/vcan_vm.py run` (generated, removed afterwards)
PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin; export PATH
say() {{ echo "{MARK}:{run_id}:$*"; }}
off() {{ sync; busybox poweroff -f 2>/dev/null; echo o > /proc/sysrq-trigger; sleep 30; }}
fail() {{ echo "setup-failed: $*" > {q(str(status_file))}; say "fail:$*"; off; }}
mount -t tmpfs -o mode=1777 tmpfs /tmp || fail 'mount tmpfs on /tmp'
mount -t tmpfs -o mode=0755 tmpfs /run || fail 'mount tmpfs on /run'
mkdir -p /dev/pts /dev/shm
mount -t devpts devpts /dev/pts || fail 'mount /dev/pts'
mount -t tmpfs -o mode=1777 tmpfs /dev/shm || fail 'mount /dev/shm'
hostname vcan-vm
ip link set lo up || fail 'ip link set lo up'
for m in {mods}; do [ -d /sys/module/$m ] || modprobe "$m" || fail "modprobe $m"; done
ip link add dev {IFACE} type vcan || fail 'ip link add dev {IFACE} type vcan'
ip link set up {IFACE} || fail 'ip link set up {IFACE}'
cd {q(str(workdir))} || fail 'cd {workdir}'
say started
{run}
echo "exit $rc" > {q(str(status_file))}.tmp && mv {q(str(status_file))}.tmp {q(str(status_file))}
sync
say "exit:$rc"
off
"""


def qemu_argv(qemu: str, kernel: Path, initrd: Path, init_script: Path, run_id: str, mem: int,
              smp: int = 2) -> list[str]:
    security = "passthrough" if os.geteuid() == 0 else "none"
    append = f"console=ttyS0 panic=-1 quiet loglevel=3 mitigations=off vcanvm_init={init_script} vcanvm_run={run_id}"
    return [qemu, "-accel", "tcg,thread=multi", "-cpu", "max", "-smp", str(smp), "-m", str(mem),
            "-nographic", "-no-reboot", "-kernel", str(kernel), "-initrd", str(initrd), "-append", append,
            "-virtfs", f"local,path=/,mount_tag=host,security_model={security},multidevs=remap,id=host0",
            "-nic", "none"]


def resolve_exit(status_text: str | None, started: bool, qemu_rc: int | None, timed_out: str = "",
                 fail_reason: str = "", console_log: Path | None = None) -> tuple[int, str]:
    """(exit status, error line or '') from what the VM left behind. Never 0 unless CMD said 0."""
    see = f"; see {console_log}" if console_log else ""
    if timed_out:
        return EXIT_ERROR, f"{timed_out}; the VM was killed{see}"
    if status_text is not None:
        text = status_text.strip()
        m = re.fullmatch(r"exit (\d+)", text)
        if m:
            return int(m.group(1)), ""
        if text.startswith("setup-failed:"):
            return EXIT_ERROR, (f"the VM could not set up {IFACE}: {text.split(':', 1)[1].strip()}; fix: "
                                f"apt-get install --reinstall linux-image-amd64 kmod{see}")
        return EXIT_ERROR, f"unreadable exit status {text!r} from the VM{see}"
    if fail_reason:
        return EXIT_ERROR, f"the VM failed before CMD ran: {fail_reason}{see}"
    if started:
        return EXIT_ERROR, (f"the VM stopped while CMD was running and wrote no exit status (qemu exit {qemu_rc}; "
                            f"kernel panic or out of memory? try --mem){see}")
    return EXIT_ERROR, f"CMD never ran: the VM stopped during boot (qemu exit {qemu_rc}){see}"


class ConsoleFilter:
    """Splits the VM console stream into CMD output and this run's marker lines."""

    def __init__(self, run_id: str, write: Callable[[str], None]) -> None:
        self.prefix = f"{MARK}:{run_id}:"
        self.write = write
        self.pending = ""
        self.events: list[str] = []  # marker payloads in order: started, exit:N, fail:...
        self.started = False
        self.ended = False

    def feed(self, text: str) -> None:
        text = self.pending + text.replace("\r", "")
        lines = text.split("\n")
        self.pending = lines.pop()
        for line in lines:
            self._line(line, complete=True)
        # a partial line is shown at once unless it may be the start of a marker
        if self.pending and "@" not in self.pending:
            self._line(self.pending, complete=False)
            self.pending = ""

    def close(self) -> None:
        if self.pending:
            self._line(self.pending, complete=False)
            self.pending = ""

    def _line(self, line: str, complete: bool) -> None:
        i = line.find(self.prefix)
        if i >= 0:
            if i:
                self.write(line[:i] + "\n")
            event = line[i + len(self.prefix):]
            self.events.append(event)
            if event == "started":
                self.started = True
            elif event.startswith(("exit:", "fail:")):
                self.ended = True
            return
        if self.started and not self.ended:  # boot and power-off chatter go to the console log only
            self.write(line + ("\n" if complete else ""))

    @property
    def fail_reason(self) -> str:
        return next((e[len("fail:"):] for e in self.events if e.startswith("fail:")), "")


@dataclasses.dataclass
class RunResult:
    code: int
    path: str  # "native" or "vm"
    kernel: str = ""  # the VM's kernel version
    boot_s: float = 0.0  # VM start to CMD start
    cmd_s: float = 0.0  # CMD start to CMD end
    wall_s: float = 0.0
    error: str = ""


class _Interrupted(Exception):
    pass


def _on_signal(signum, frame):  # noqa: ARG001
    raise _Interrupted(signal.Signals(signum).name)


def run_in_vm(cmd: Sequence[str], *, timeout: float, boot_timeout: float, mem: int, tools: VmTools,
              build_dir: Path, initrd: Path | None = None, extra_env: dict[str, str] | None = None,
              out=None) -> RunResult:
    out = out or sys.stdout
    t0 = time.monotonic()
    kernel = tools.kernel
    assert kernel is not None and tools.qemu
    if initrd is None:
        initrd = build_initramfs(build_dir, kernel, tools.busybox, tools.cpio or "cpio")
    run_id = secrets.token_hex(6)
    run_dir = build_dir / f"run-{os.getpid()}-{run_id}"
    if re.search(r"\s", str(run_dir)):
        raise VcanVmError(f"the build directory {build_dir} contains white space (the kernel command line "
                          f"cannot carry it); fix: use a path without spaces (--build-dir)")
    run_dir.mkdir(parents=True)
    try:
        return _run_vm_dir(cmd, run_dir, run_id, t0, timeout=timeout, boot_timeout=boot_timeout, mem=mem,
                           tools=tools, build_dir=build_dir, initrd=initrd, extra_env=extra_env, out=out)
    finally:
        shutil.rmtree(run_dir, ignore_errors=True)


def _run_vm_dir(cmd, run_dir: Path, run_id: str, t0: float, *, timeout, boot_timeout, mem, tools, build_dir,
                initrd, extra_env, out) -> RunResult:
    kernel = tools.kernel
    console_log = build_dir / "console.log"  # the last run's console (moved there when the run ends)
    run_console = run_dir / "console.log"
    status_file = run_dir / "status"
    init_script = run_dir / "init.sh"
    tty = out.isatty() if hasattr(out, "isatty") else False  # then CMD writes to the VM's console tty
    env = vm_env(dict(os.environ), ROOT, extra_env, tty=tty,
                 columns=shutil.get_terminal_size((0, 0)).columns if tty else 0)
    init_script.write_text(run_init_script(cmd, env, ROOT, status_file, run_id, tty=tty))
    init_script.chmod(0o755)
    argv = qemu_argv(tools.qemu, boot_image(build_dir, kernel), initrd, init_script, run_id, mem)
    log(f"path: VM with kernel {kernel.version} (QEMU TCG, -smp 2, -m {mem}); host kernel {os.uname().release} "
        f"cannot run {IFACE}")
    proc = None
    timed_out = ""
    started_at = ended_at = None

    def write(text: str) -> None:
        out.write(text)
        out.flush()

    filt = ConsoleFilter(run_id, write)
    old = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    logf = open(run_console, "w", encoding="utf-8", errors="replace")
    try:
        proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                start_new_session=True)
        fd = proc.stdout.fileno()
        while True:
            ready, _, _ = select.select([fd], [], [], 0.5)
            if ready:
                data = os.read(fd, 65536)
                if not data:
                    break  # QEMU closed its console: it has ended
                text = data.decode("utf-8", errors="replace")
                logf.write(text)
                logf.flush()  # readable while the VM runs
                was_started = filt.started
                filt.feed(text)
                if filt.started and not was_started:
                    started_at = time.monotonic()
                    log(f"VM booted in {started_at - t0:.1f} s; {IFACE} up; running: {shlex.join(cmd)}")
                if ended_at is None and filt.ended:
                    ended_at = time.monotonic()
            now = time.monotonic()
            if now - t0 > timeout:
                timed_out = (f"timed out after {timeout:g} s (--timeout) "
                             + ("while CMD was running" if filt.started else "before CMD started"))
                break
            if not filt.started and not filt.ended and now - t0 > boot_timeout:
                timed_out = f"CMD never ran: the VM did not finish booting within {boot_timeout:g} s (--boot-timeout)"
                break
            if ended_at is not None and now - ended_at > 30:
                break  # powering off too slowly: the status file is already written
        filt.close()
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(0 if timed_out or ended_at is not None else 30)
    except _Interrupted as exc:
        timed_out = f"interrupted by {exc}"
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if proc is not None:
            _kill_group(proc)
        logf.close()
        with contextlib.suppress(OSError):
            run_console.replace(console_log)
    if filt.started and ended_at is None:
        ended_at = time.monotonic()
    status_text = status_file.read_text() if status_file.exists() else None
    code, err = resolve_exit(status_text, filt.started, proc.returncode if proc else None, timed_out,
                             filt.fail_reason, console_log)
    if err and not filt.started:
        _show_tail(console_log)
    boot = (started_at - t0) if started_at else 0.0
    return RunResult(code, "vm", kernel.version, boot, (ended_at - started_at) if started_at else 0.0,
                     time.monotonic() - t0, err)


def _kill_group(proc: subprocess.Popen) -> None:
    """Stop the QEMU we started (its own session), SIGTERM then SIGKILL."""
    if proc.poll() is not None:
        return
    for sig, wait in ((signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(wait)
            return
        except subprocess.TimeoutExpired:
            continue


def _show_tail(console_log: Path, lines: int = 25) -> None:
    try:
        tail = console_log.read_text(errors="replace").replace("\r", "").splitlines()[-lines:]
    except OSError:
        return
    if tail:
        log(f"last {len(tail)} console lines of the VM:")
        for line in tail:
            print(f"    {line}", file=sys.stderr)


def run_native(cmd: Sequence[str], probe: NativeProbe, *, timeout: float,
               extra_env: dict[str, str] | None = None) -> RunResult:
    t0 = time.monotonic()
    log(f"path: native {IFACE} ({'created here' if probe.created else 'already up'}) on kernel {os.uname().release}")
    env = dict(os.environ)
    venv_bin = ROOT / ".venv" / "bin"
    if venv_bin.is_dir() and str(venv_bin) not in env.get("PATH", "").split(":"):
        env["PATH"] = f"{venv_bin}:{env.get('PATH', '')}"
    env["TEST_SOCKETCAN"] = IFACE
    env.update(extra_env or {})
    proc = None
    err = ""
    old = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        try:
            proc = subprocess.Popen(list(cmd), cwd=ROOT, env=env, start_new_session=True)
        except OSError as exc:
            return RunResult(EXIT_ERROR, "native", error=f"cannot start {cmd[0]}: {exc.strerror}; fix: check the "
                             f"command (it runs in {ROOT})")
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            err = f"timed out after {timeout:g} s (--timeout); CMD was killed"
    except _Interrupted as exc:
        err = f"interrupted by {exc}; CMD was killed"
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if proc is not None:
            _kill_group(proc)
        if probe.created:
            subprocess.run(["ip", "link", "delete", IFACE], capture_output=True)
    code = EXIT_ERROR if err else proc.returncode
    if code < 0:  # killed by a signal: the shell's convention
        code = 128 - code
    wall = time.monotonic() - t0
    return RunResult(code, "native", cmd_s=wall, wall_s=wall, error=err)


def run(cmd: Sequence[str], *, timeout: float = DEFAULT_TIMEOUT, boot_timeout: float = DEFAULT_BOOT_TIMEOUT,
        mem: int = DEFAULT_MEM, force_vm: bool = False, install: bool = True, qemu: str = "qemu-system-x86_64",
        kernel_image: Path | None = None, initrd: Path | None = None, build_dir: Path = BUILD_DIR,
        extra_env: dict[str, str] | None = None, out=None) -> RunResult:
    """Run `cmd` with a real vcan0 (native, else the VM). Raises VcanVmError when neither is possible."""
    if not cmd:
        raise VcanVmError("no command given; fix: scripts/vcan_vm.py run -- CMD ARGS...")
    native = NativeProbe(False, "--vm given") if force_vm else probe_native()
    if native.ok:
        if not shutil.which("cansend") and install and os.geteuid() == 0 and shutil.which("apt-get"):
            apt_install(["can-utils"])
        return run_native(cmd, native, timeout=timeout, extra_env=extra_env)
    if kernel_image is not None and not kernel_image.exists():
        raise VcanVmError(f"--kernel {kernel_image}: no such file; fix: give a kernel image such as "
                          f"/boot/vmlinuz-$(uname -r) of a kernel with CAN modules, or leave --kernel out")
    if initrd is not None and not initrd.exists():
        raise VcanVmError(f"--initrd {initrd}: no such file; fix: leave --initrd out (the script builds one)")
    tools = find_vm_tools(qemu, kernel_image)
    missing = _hard_missing(tools, initrd)
    install_error = ""
    if missing or not tools.cansend:
        install_error = apt_install(list(PACKAGES)) if install else "--no-install given"
        if not install_error:
            tools = find_vm_tools(qemu, kernel_image)
            missing = _hard_missing(tools, initrd)
            if missing:
                install_error = "installed, but still missing"
    if missing:
        raise VcanVmError(neither_message(native, missing, install_error))
    if not tools.cansend:
        log(f"warning: no cansend/candump (can-utils) here ({install_error}); tests that inject frames will fail")
    if native.reason != "--vm given":
        log(f"no native {IFACE}: {native.reason}")
    build_dir.mkdir(parents=True, exist_ok=True)
    return run_in_vm(cmd, timeout=timeout, boot_timeout=boot_timeout, mem=mem, tools=tools, build_dir=build_dir,
                     initrd=initrd, extra_env=extra_env, out=out)


# ---------------------------------------------------------------- command line

def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


def _env_pair(text: str) -> tuple[str, str]:
    key, sep, value = text.partition("=")
    if not sep or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", key):
        raise argparse.ArgumentTypeError(f"{text!r} is not KEY=VALUE")
    return key, value


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="scripts/vcan_vm.py", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run CMD with vcan0 up (native or in the VM)")
    r.add_argument("--timeout", type=_positive, default=DEFAULT_TIMEOUT,
                   help=f"seconds for the whole run including the VM boot (default {DEFAULT_TIMEOUT:.0f}); "
                        "the VM or CMD is killed after it")
    r.add_argument("--boot-timeout", type=_positive, default=DEFAULT_BOOT_TIMEOUT,
                   help=f"seconds for the VM to boot to CMD (default {DEFAULT_BOOT_TIMEOUT:.0f})")
    r.add_argument("--mem", type=int, default=DEFAULT_MEM, help=f"VM memory in MB (default {DEFAULT_MEM})")
    r.add_argument("--vm", action="store_true", help="use the VM even where a native vcan0 is possible")
    r.add_argument("--no-install", action="store_true", help="do not apt-get install missing packages")
    r.add_argument("--env", type=_env_pair, action="append", default=[], metavar="KEY=VALUE",
                   help="extra environment for CMD (repeatable)")
    r.add_argument("--kernel", type=Path, help="VM kernel image (default: the newest /boot/vmlinuz-* with CAN)")
    r.add_argument("--initrd", type=Path, help="VM initramfs (default: built in --build-dir)")
    r.add_argument("--qemu", default="qemu-system-x86_64", help="QEMU binary (default qemu-system-x86_64)")
    r.add_argument("--build-dir", type=Path, default=BUILD_DIR, help=f"artefacts (default {BUILD_DIR})")
    r.add_argument("cmd", nargs=argparse.REMAINDER, help="-- CMD ARGS...")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    cmd = list(args.cmd)
    if cmd and cmd[0] == "--":
        cmd = cmd[1:]
    if args.mem < 256:
        log(f"--mem {args.mem}: too small for the VM; fix: give at least 256 (default {DEFAULT_MEM})")
        return EXIT_ERROR
    try:
        res = run(cmd, timeout=args.timeout, boot_timeout=args.boot_timeout, mem=args.mem, force_vm=args.vm,
                  install=not args.no_install, qemu=args.qemu, kernel_image=args.kernel, initrd=args.initrd,
                  build_dir=args.build_dir.resolve(), extra_env=dict(args.env))
    except VcanVmError as exc:
        log(f"error: {exc}")
        return EXIT_ERROR
    if res.error:
        log(f"error: {res.error}")
    if res.path == "vm":
        log(f"VM boot {res.boot_s:.1f} s, CMD {res.cmd_s:.1f} s, wall {res.wall_s:.1f} s; exit status {res.code}")
    else:
        log(f"CMD {res.cmd_s:.1f} s; exit status {res.code}")
    return res.code


if __name__ == "__main__":
    sys.exit(main())
