# Guest script of vm_drm_bochs: bochs-drm on QEMU's standard VGA. The host takes a monitor screendump
# once the test pattern is on screen and compares it with the pattern made on the host.
#vm: --monitor-on=OCELLUS-DRM-SHOWN=screendump {workdir}/screen.ppm
#vm: --host-check=python3 {script_dir}/compare_screendump.py {workdir}/screen.ppm {workdir}/console.log {binary:test_drm_bochs}
load_module bochs || exit 1
n=0
while [ ! -e /dev/dri/card0 ] && [ $n -lt 50 ]; do sleep 0.1; n=$((n + 1)); done
[ -e /dev/dri/card0 ] || { echo "FAIL: bochs-drm made no /dev/dri/card0"; exit 1; }
test_drm_bochs --hold-ms 3000
rc=$?
[ "$rc" = 77 ] && exit 1
exit $rc
