#!/usr/bin/env python3
"""Runs a test inside a QEMU guest booted with Debian 12's own kernel.

The kernel package (linux-image-<version>-<arch>, the one the linux-image-amd64 / linux-image-arm64
metapackage depends on) is fetched with `apt-get download` and unpacked with `dpkg-deb -x` into a
cache outside the tree ($OCELLUS_CACHE/vm/<arch>, default /var/cache/ocellus/vm), rebuilt when
absent. On amd64 the uncompressed vmlinux is cut out of the XZ-compressed bzImage and booted through
its PVH entry, which saves the decompression that dominates boot time under software emulation.

For each test an initramfs (newc cpio) is built holding busybox-static, the test binaries and the
host tools with every shared library they need (resolved from the ELF NEEDED entries, from the host
for amd64 or from the cross sysroot for arm64), the requested kernel modules with their
dependencies (ordered by `modprobe --show-depends` against a `depmod -b` tree), extra files and the
guest script. The guest's /init mounts proc, sys, devtmpfs and a tmpfs, runs the script with
helpers `load_module NAME [PARAMS]` and `unload_module NAME`, prints its exit status and powers off.

The host measures time (the guest clock drifts under emulation), enforces a timeout, prints the
guest's console and exits with the script's status: 0 pass, 77 skipped (also when QEMU or the kernel
cannot be obtained), anything else a failure.

Optional host-side steps (new options; a guest script can also carry them in lines starting with
`#vm: `, e.g. `#vm: --monitor-on=MARKER=screendump {workdir}/screen.ppm`):
  --monitor-on MARKER=COMMAND  QEMU gets a monitor on a unix socket; the first console line holding
                               MARKER sends COMMAND to it (e.g. `screendump FILE`, `system_powerdown`)
  --host-check COMMAND         after the guest script exits 0, COMMAND runs on the host (sh -c) and its
                               status is the result
  --guest-package PKG          for a foreign architecture, the Debian package PKG (for its programs) is
                               fetched into the cache; --host-tool paths are looked up there first
COMMANDs expand {workdir}, {script_dir} and {binary:NAME} (the --binary whose file name is NAME).
"""

import argparse
import fcntl
import lzma
import gzip
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import time

SKIP = 77
RESULT_MARK = "OCELLUS-VM-EXIT"
BEGIN_MARK = "OCELLUS-VM-BEGIN"

ARCHES = {
    "amd64": {
        "qemu": "qemu-system-x86_64",
        "machine": ["-M", "pc", "-cpu", "max"],
        "console": "ttyS0",
        "libdirs": ["/lib/x86_64-linux-gnu", "/usr/lib/x86_64-linux-gnu", "/lib64", "/usr/lib64"],
        "sysroot": "",
    },
    "arm64": {
        "qemu": "qemu-system-aarch64",
        "machine": ["-M", "virt", "-cpu", "cortex-a57"],
        "console": "ttyAMA0",
        "libdirs": ["/lib/aarch64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/lib"],
        "sysroot": os.environ.get("OCELLUS_SYSROOT_ARM64",
                                  os.path.join(os.environ.get("OCELLUS_CACHE", "/var/cache/ocellus"), "sysroot-arm64")),
    },
}


def skip(why):
    print(f"skipped: {why}")
    sys.exit(SKIP)


def run(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)


# ---------------------------------------------------------------- kernel cache

def extract_vmlinux(bzimage, out):
    """The uncompressed ELF kernel inside an XZ-compressed bzImage (what extract-vmlinux does)."""
    data = open(bzimage, "rb").read()
    magic = b"\xfd7zXZ\x00"
    start = data.find(magic)
    while start >= 0:
        try:
            dec = lzma.LZMADecompressor()
            elf = dec.decompress(data[start:])
            if elf[:4] == b"\x7fELF":
                with open(out, "wb") as f:
                    f.write(elf)
                return True
        except lzma.LZMAError:
            pass
        start = data.find(magic, start + 1)
    return False


def apt_options(arch, root):
    """apt options for fetching packages of `arch`. The host's own architecture uses the host's
    apt state; a foreign one gets a private state under the cache (its own `apt-get update`), so
    the host's dpkg configuration is left alone."""
    if arch == "amd64":
        return []
    sources = os.path.join(ARCHES[arch]["sysroot"], "etc/apt/sources.list")
    if not os.path.exists(sources):
        sources = "/etc/apt/sources.list.d/debian.sources"
    state = os.path.join(root, "apt")
    for d in ["state/lists/partial", "cache/archives/partial"]:
        os.makedirs(os.path.join(state, d), exist_ok=True)
    opts = ["-o", f"Dir::State={state}/state", "-o", f"Dir::Cache={state}/cache", "-o", f"APT::Architecture={arch}",
            "-o", f"APT::Architectures={arch}", "-o", "Dir::State::status=/dev/null",
            "-o", f"Dir::Etc::SourceList={sources}", "-o", "Dir::Etc::SourceParts=/nonexistent"]
    if not os.listdir(os.path.join(state, "state/lists")) or os.listdir(os.path.join(state, "state/lists")) == ["partial"]:
        try:
            run(["apt-get", *opts, "update"])
        except subprocess.CalledProcessError as e:
            skip(f"apt-get update for {arch} failed: {e.stderr.strip()}")
    return opts


def download_and_unpack(arch, root, package, dest):
    """apt-get download `package` and dpkg-deb -x it into dest."""
    opts = apt_options(arch, root)
    work = tempfile.mkdtemp(dir=root)
    try:
        run(["apt-get", *opts, "download", package], cwd=work)
    except subprocess.CalledProcessError as e:
        shutil.rmtree(work)
        skip(f"apt-get download {package} failed: {e.stderr.strip()}")
    deb = [f for f in os.listdir(work) if f.endswith(".deb")][0]
    shutil.rmtree(dest, ignore_errors=True)
    run(["dpkg-deb", "-x", os.path.join(work, deb), dest])
    shutil.rmtree(work)


def prepare_kernel(arch, cache):
    """Returns (kernel image, modules root, version, static busybox); fills the cache when absent."""
    root = os.path.join(cache, arch)
    os.makedirs(root, exist_ok=True)
    with open(os.path.join(root, ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        stamp = os.path.join(root, "version")
        if not os.path.exists(stamp):
            meta = f"linux-image-{arch}"
            try:
                deps = run(["apt-cache", *apt_options(arch, root), "depends", meta]).stdout
            except (subprocess.CalledProcessError, FileNotFoundError) as e:
                skip(f"cannot resolve {meta} with apt-cache ({e})")
            m = re.search(r"Depends: (linux-image-[0-9][^\s:]*)", deps)
            if not m:
                skip(f"{meta} names no kernel image package")
            unpacked = os.path.join(root, "unpacked")
            download_and_unpack(arch, root, m.group(1), unpacked)
            if arch != "amd64":
                download_and_unpack(arch, root, "busybox-static", os.path.join(root, "busybox"))
            version = os.listdir(os.path.join(unpacked, "lib", "modules"))[0]
            run(["depmod", "-b", unpacked, version])
            image = os.path.join(unpacked, "boot", f"vmlinuz-{version}")
            if arch == "amd64":
                if not extract_vmlinux(image, os.path.join(root, "kernel")):
                    shutil.copy(image, os.path.join(root, "kernel"))  # boot the bzImage (slower)
            else:
                raw = open(image, "rb").read()
                if raw[:2] == b"\x1f\x8b":
                    raw = gzip.decompress(raw)
                with open(os.path.join(root, "kernel"), "wb") as f:
                    f.write(raw)
            with open(stamp, "w") as f:
                f.write(version + "\n")
        version = open(stamp).read().strip()
    busybox = "/bin/busybox" if arch == "amd64" else os.path.join(root, "busybox/bin/busybox")
    return os.path.join(root, "kernel"), os.path.join(root, "unpacked"), version, busybox


def prepare_guest_package(arch, cache, package):
    """Unpacks the Debian package `package` of a foreign arch into the cache; returns its root."""
    root = os.path.join(cache, arch)
    dest = os.path.join(root, "packages", package)
    with open(os.path.join(root, ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not os.path.isdir(dest):
            os.makedirs(os.path.dirname(dest), exist_ok=True)
            download_and_unpack(arch, root, package, dest)
    return dest


# ---------------------------------------------------------------- initramfs

def elf_info(path):
    """(interpreter or None, NEEDED names, RUNPATH dirs) from readelf."""
    out = run(["readelf", "-d", "-l", "-W", path]).stdout
    interp = re.search(r"\[Requesting program interpreter: ([^\]]+)\]", out)
    needed = re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", out)
    runpath = []
    for m in re.findall(r"\((?:RUNPATH|RPATH)\)\s+Library (?:runpath|rpath): \[([^\]]+)\]", out):
        runpath += m.split(":")
    return (interp.group(1) if interp else None), needed, runpath


def library_dirs(arch):
    """The dynamic linker's search path of the target root: the defaults plus ld.so.conf.d."""
    spec = ARCHES[arch]
    root = spec["sysroot"] or "/"
    dirs = list(spec["libdirs"])
    conf = os.path.join(root, "etc/ld.so.conf.d")
    if os.path.isdir(conf):
        for name in sorted(os.listdir(conf)):
            for line in open(os.path.join(conf, name)):
                line = line.strip()
                if line.startswith("/"):
                    dirs.append(line)
    return dirs + ["/lib", "/usr/lib"]


def add_with_libraries(stage, path, dest, arch):
    """Copies an ELF file to stage/dest and every shared library it needs to the same paths."""
    spec = ARCHES[arch]
    sysroot = spec["sysroot"]
    libdirs = library_dirs(arch)
    copy_file(path, os.path.join(stage, dest.lstrip("/")))
    todo = [path]
    seen = set()
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        try:
            interp, needed, runpath = elf_info(f)
        except subprocess.CalledProcessError:
            continue  # a script, not an ELF file
        wanted = []
        if interp:
            wanted.append((interp, os.path.join(sysroot, interp.lstrip("/")) if sysroot else interp))
        for name in needed:
            for d in runpath + libdirs:
                host = os.path.join(sysroot, d.lstrip("/")) if sysroot and not d.startswith(sysroot) else d
                cand = os.path.join(host, name)
                if os.path.exists(cand):
                    wanted.append((os.path.join(d if not sysroot else d, name), cand))
                    break
            else:
                raise SystemExit(f"{f}: shared library {name} not found in {libdirs}")
        for guest, host in wanted:
            copy_file(host, os.path.join(stage, guest.lstrip("/")), sysroot)
            todo.append(host if not os.path.islink(host) else resolve_in(host, sysroot))


def resolve_in(path, sysroot):
    """Follows symlinks, absolute targets taken inside the sysroot."""
    for _ in range(40):
        if not os.path.islink(path):
            return path
        target = os.readlink(path)
        if target.startswith("/"):
            path = os.path.join(sysroot, target.lstrip("/")) if sysroot else target
        else:
            path = os.path.join(os.path.dirname(path), target)
    return path


def copy_file(host, dest, sysroot=""):
    os.makedirs(os.path.dirname(dest), exist_ok=True)
    if not os.path.exists(dest):
        shutil.copy2(resolve_in(host, sysroot), dest)


def module_order(modroot, version, name):
    """The .ko files (host paths) to insmod for `name`, dependencies first; builtins omitted."""
    out = run(["modprobe", "-d", modroot, "-S", version, "--show-depends", name]).stdout
    files = []
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0] == "insmod":
            files.append(parts[1])
    return files


INIT = r"""#!/bin/sh
export PATH=/test/bin:/bin:/sbin:/usr/bin:/usr/sbin
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
mkdir -p /dev/pts /tmp /run
mount -t tmpfs tmpfs /tmp
export OCELLUS_VM=1 OCELLUS_VM_ARCH=@ARCH@ HOME=/tmp TMPDIR=/tmp
. /lib/ocellus-vm.sh
echo @BEGIN@
( . /test/script.sh )
rc=$?
echo "@RESULT@ $rc"
sync
poweroff -f
"""

HELPERS = r"""# Helpers for guest scripts.
# load_module NAME [PARAM=VALUE ...]: insmod NAME's dependencies in order, then NAME with PARAMs.
load_module() {
    name=$1
    shift
    for dep in $(cat /lib/modules/"$name".order); do
        base=$(basename "$dep" .ko)
        if [ "$base" = "$name" ]; then
            insmod /lib/modules/"$dep" "$@" || return 1
        elif ! grep -q "^$(echo "$base" | tr - _) " /proc/modules; then
            insmod /lib/modules/"$dep" || return 1
        fi
    done
}
# unload_module NAME: rmmod NAME (its dependencies stay loaded).
unload_module() {
    rmmod "$1"
}
"""


def build_initramfs(args, stage, modroot, version, busybox, package_roots=()):
    for d in ["bin", "sbin", "usr/bin", "usr/sbin", "proc", "sys", "dev", "tmp", "lib/modules", "test/bin",
              "test/data"]:
        os.makedirs(os.path.join(stage, d), exist_ok=True)
    if not os.path.exists(busybox):
        skip(f"{busybox} is missing (apt-get install busybox-static)")
    shutil.copy2(busybox, os.path.join(stage, "bin/busybox"))
    # The applet list of the host's busybox-static (same Debian version as the target's).
    applets = run([args.busybox, "--list"]).stdout.split()
    for a in applets:
        link = os.path.join(stage, "bin", a)
        if not os.path.exists(link):
            os.symlink("busybox", link)

    for b in args.binary:
        add_with_libraries(stage, b, "/test/bin/" + os.path.basename(b), args.arch)
    for t in args.host_tool:
        if args.arch != "amd64":
            t_host = os.path.join(ARCHES[args.arch]["sysroot"], t.lstrip("/"))
            for r in package_roots:
                if os.path.exists(os.path.join(r, t.lstrip("/"))):
                    t_host = os.path.join(r, t.lstrip("/"))
                    break
        else:
            t_host = t
        if not os.path.exists(t_host):
            skip(f"host tool {t_host} is missing")
        add_with_libraries(stage, t_host, t, args.arch)
    for f in args.file:
        shutil.copy2(f, os.path.join(stage, "test/data", os.path.basename(f)))

    for m in args.module:
        files = module_order(modroot, version, m)
        order = []
        for ko in files:
            base = os.path.basename(ko)
            dest = os.path.join(stage, "lib/modules", base)
            if not os.path.exists(dest):
                shutil.copy2(ko, dest)
            order.append(base)
        with open(os.path.join(stage, "lib/modules", m + ".order"), "w") as f:
            f.write("\n".join(order) + "\n")

    with open(os.path.join(stage, "init"), "w") as f:
        f.write(INIT.replace("@ARCH@", args.arch).replace("@BEGIN@", BEGIN_MARK).replace("@RESULT@", RESULT_MARK))
    os.chmod(os.path.join(stage, "init"), 0o755)
    with open(os.path.join(stage, "lib/ocellus-vm.sh"), "w") as f:
        f.write(HELPERS)
    shutil.copy2(args.script, os.path.join(stage, "test/script.sh"))

    cpio = os.path.join(args.workdir, "initramfs.cpio")
    names = subprocess.run(["find", "."], cwd=stage, check=True, capture_output=True).stdout
    with open(cpio, "wb") as out:
        subprocess.run(["cpio", "-o", "-H", "newc", "--quiet"], cwd=stage, input=names, stdout=out, check=True)
    return cpio


# ---------------------------------------------------------------- host-side steps

def expand(command, args):
    """{workdir}, {script_dir} and {binary:NAME} in a host-side command."""
    def binary(m):
        for b in args.binary:
            if os.path.basename(b) == m.group(1):
                return b
        raise SystemExit(f"{{binary:{m.group(1)}}}: no --binary named {m.group(1)}")
    command = re.sub(r"\{binary:([^}]+)\}", binary, command)
    return command.replace("{workdir}", args.workdir).replace("{script_dir}", os.path.dirname(os.path.abspath(args.script)))


def monitor_command(path, command, timeout_s=30.0):
    """Sends one command to QEMU's human monitor and waits for its next prompt (the command is done)."""
    s = socket.socket(socket.AF_UNIX)
    s.settimeout(timeout_s)
    s.connect(path)
    buf = b""
    def until_prompt():
        nonlocal buf
        while b"(qemu) " not in buf:
            chunk = s.recv(4096)
            if not chunk:
                raise OSError("monitor closed")
            buf += chunk
        reply, buf = buf.split(b"(qemu) ", 1)
        return reply
    until_prompt()  # banner
    s.sendall(command.encode() + b"\n")
    reply = until_prompt().decode("utf-8", "replace")
    s.close()
    # The reply starts with the echoed command line (with terminal escapes); keep what follows it.
    lines = [l for l in re.sub(r"\x1b\[[0-9;]*[A-Za-z]", "", reply).replace("\r", "").split("\n")[1:] if l.strip()]
    return "\n".join(lines)


def watch_console(proc, log_path, triggers, monitor, timeout_s, t_boot):
    """Waits for QEMU like proc.wait(timeout), sending each trigger's monitor command when its marker
    first appears on the console. Returns True on a timeout."""
    pending = list(triggers)
    seen = 0
    text = ""
    while True:
        try:
            proc.wait(timeout=0.05)
            return False
        except subprocess.TimeoutExpired:
            pass
        if time.monotonic() - t_boot > timeout_s:
            proc.kill()
            proc.wait()
            return True
        if not pending:
            continue
        with open(log_path, "rb") as f:
            f.seek(seen)
            chunk = f.read()
        seen += len(chunk)
        text += chunk.decode("utf-8", "replace")
        for marker, command in list(pending):
            if marker in text:
                pending.remove((marker, command))
                t = time.monotonic() - t_boot
                try:
                    reply = monitor_command(monitor, command)
                    print(f"vm: '{marker}' at {t:.1f} s -> monitor '{command}' done in "
                          f"{time.monotonic() - t_boot - t:.2f} s" + (f": {reply}" if reply else ""), flush=True)
                except OSError as e:
                    print(f"vm: '{marker}' at {t:.1f} s -> monitor '{command}' failed: {e}", flush=True)


# ---------------------------------------------------------------- boot

def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--arch", default="amd64", choices=sorted(ARCHES))
    p.add_argument("--name", required=True)
    p.add_argument("--workdir", required=True)
    p.add_argument("--script", required=True)
    p.add_argument("--binary", action="append", default=[])
    p.add_argument("--module", action="append", default=[])
    p.add_argument("--host-tool", action="append", default=[])
    p.add_argument("--file", action="append", default=[])
    p.add_argument("--qemu-arg", action="append", default=[])
    p.add_argument("--memory-mb", type=int, default=512)
    p.add_argument("--timeout-s", type=float, default=60)
    p.add_argument("--cache", default=os.path.join(os.environ.get("OCELLUS_CACHE", "/var/cache/ocellus"), "vm"))
    p.add_argument("--busybox", default="/bin/busybox", help="host busybox, for its applet list")
    p.add_argument("--monitor-on", action="append", default=[], metavar="MARKER=COMMAND",
                   help="send COMMAND to the QEMU monitor when the console first shows MARKER")
    p.add_argument("--host-check", action="append", default=[], metavar="COMMAND",
                   help="host command run after the guest passed; its status is the result")
    p.add_argument("--guest-package", action="append", default=[], metavar="PKG",
                   help="foreign-arch Debian package whose programs --host-tool may name")
    args = p.parse_args()
    # Runner options a guest script carries (`#vm: --option=value` lines).
    extra = [line[len("#vm:"):].strip() for line in open(args.script) if line.startswith("#vm:")]
    if extra:
        args = p.parse_args(sys.argv[1:] + extra)
    triggers = []
    for t in args.monitor_on:
        marker, sep, command = t.partition("=")
        if not sep or not marker or not command:
            p.error(f"--monitor-on wants MARKER=COMMAND, got '{t}'")
        triggers.append((marker, expand(command, args)))

    spec = ARCHES[args.arch]
    qemu = shutil.which(spec["qemu"])
    if not qemu:
        skip(f"{spec['qemu']} is not installed")
    for tool in ["cpio", "readelf", "depmod", "modprobe", "dpkg-deb", "apt-get"]:
        if not shutil.which(tool) and not os.path.exists(f"/sbin/{tool}"):
            skip(f"{tool} is not installed")

    t0 = time.monotonic()
    kernel, modroot, version, busybox = prepare_kernel(args.arch, args.cache)
    shutil.rmtree(args.workdir, ignore_errors=True)
    stage = os.path.join(args.workdir, "root")
    os.makedirs(stage)
    package_roots = [prepare_guest_package(args.arch, args.cache, g) for g in args.guest_package
                     if args.arch != "amd64"]
    cpio = build_initramfs(args, stage, modroot, version, busybox, package_roots)
    t_prepared = time.monotonic()

    # The kernel unpacks the initramfs into RAM next to the compressed copy: with less than about
    # 2.5 times its size the unpacking fails and the guest panics with "No working init found".
    cpio_mb = os.path.getsize(cpio) / (1 << 20)
    if cpio_mb * 2.5 > args.memory_mb:
        print(f"vm {args.name}: FAILED: the initramfs is {cpio_mb:.0f} MiB, too big for {args.memory_mb} MiB of guest "
              f"memory (give the test MEMORY_MB {int(cpio_mb * 2.5) + 64}, or link fewer libraries)")
        return 1

    monitor = "none"
    if triggers:
        # A unix socket path must stay under 108 bytes: keep it in a short temporary directory.
        monitor_dir = tempfile.mkdtemp(prefix="ocellus-vm-")
        monitor_path = os.path.join(monitor_dir, "monitor.sock")
        monitor = f"unix:{monitor_path},server=on,wait=off"
    cmd = [qemu, *spec["machine"], "-m", str(args.memory_mb), "-smp", "1", "-nic", "none", "-display", "none",
           "-serial", "stdio", "-monitor", monitor, "-no-reboot", "-kernel", kernel, "-initrd", cpio,
           "-append", f"console={spec['console']} quiet loglevel=3 panic=-1 rdinit=/init", *args.qemu_arg]
    log_path = os.path.join(args.workdir, "console.log")
    print(f"vm {args.name}: Debian kernel {version} ({args.arch}), initramfs {os.path.getsize(cpio) // 1024} KiB, "
          f"prepared in {t_prepared - t0:.1f} s", flush=True)
    with open(log_path, "wb") as log:
        t_boot = time.monotonic()
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT)
        if triggers:
            timed_out = watch_console(proc, log_path, triggers, monitor_path, args.timeout_s, t_boot)
            shutil.rmtree(monitor_dir, ignore_errors=True)
        else:
            try:
                proc.wait(timeout=args.timeout_s)
                timed_out = False
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
                timed_out = True
        t_end = time.monotonic()
    console = open(log_path, "rb").read().decode("utf-8", "replace").replace("\r", "")
    begin = console.find(BEGIN_MARK)
    print(console[begin + len(BEGIN_MARK) + 1:] if begin >= 0 else console, end="")
    m = re.search(rf"^{RESULT_MARK} (\d+)$", console, re.M)
    vm_s = t_end - t_boot
    print(f"vm {args.name}: VM run time {vm_s:.1f} s (boot, test, power-off; host clock)")
    if timed_out:
        print(f"vm {args.name}: FAILED: no power-off within {args.timeout_s:.0f} s (console in {log_path})")
        return 1
    if not m:
        print(f"vm {args.name}: FAILED: the guest printed no result (qemu exit {proc.returncode}; "
              f"console in {log_path})")
        return 1
    rc = int(m.group(1))
    print(f"vm {args.name}: guest script exit {rc}")
    for check in args.host_check if rc == 0 else []:
        command = expand(check, args)
        rc = subprocess.run(["sh", "-c", command], cwd=args.workdir).returncode
        print(f"vm {args.name}: host check exit {rc}: {command}")
        if rc != 0:
            break
    return rc


if __name__ == "__main__":
    sys.exit(main())
