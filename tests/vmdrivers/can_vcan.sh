# Guest script of vm_can_vcan: vcan0 on the real kernel's CAN core, can-utils as independent peers.
#vm: --guest-package=can-utils
load_module can-raw || exit 1
load_module vcan || exit 1
ip link add dev vcan0 type vcan || exit 1
# vcan starts with the CAN FD MTU (72): vcan0 is made classic (16), vcan1 keeps FD.
ip link set vcan0 mtu 16 || exit 1
ip link set vcan0 up || exit 1
ip link add dev vcan1 type vcan || exit 1
ip link set vcan1 mtu 72 || exit 1
ip link set vcan1 up || exit 1
t0=$(date +%s)
test_can_vcan --fd-interface vcan1
rc=$?
echo "vm_can_vcan: test_can_vcan exit $rc after $(( $(date +%s) - t0 )) s (guest clock)"
# The guest was set up for the test: a skip (no vcan0, no PF_CAN, no can-utils) is a failure here.
[ "$rc" = 77 ] && exit 1
exit $rc
