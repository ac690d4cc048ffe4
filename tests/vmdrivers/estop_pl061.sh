# Guest script of vm_estop_pl061: the e-stop on PL061 line 3, the drives on vcan0. The host answers each
# "armed" line with a monitor system_powerdown (a pulse on line 3).
#vm: --monitor-on=OCELLUS-ESTOP-ARMED-1=system_powerdown
#vm: --monitor-on=OCELLUS-ESTOP-ARMED-2=system_powerdown
#vm: --monitor-on=OCELLUS-ESTOP-ARMED-3=system_powerdown
load_module can-raw || exit 1
load_module vcan || exit 1
ip link add dev vcan0 type vcan || exit 1
ip link set vcan0 mtu 16 || exit 1
ip link set vcan0 up || exit 1
# 20 ms: the guest is a software-emulated arm64 with one CPU for four threads on a shared host; the
# 5 ms goal is asserted by the host test test_estop_latency.
test_estop_pl061 --trials 3 --max-ms 20
rc=$?
[ "$rc" = 77 ] && exit 1
exit $rc
