# Guest script of vm_wheel_odometry_vcan: the wheel drives' master, two simulated drives and the
# listen-only wheel odometry on vcan0.
load_module can-raw || exit 1
load_module vcan || exit 1
ip link add dev vcan0 type vcan || exit 1
ip link set vcan0 up || exit 1
test_wheel_odometry_vcan --interface vcan0
rc=$?
# The guest was set up for the test: a skip (no vcan0, no PF_CAN) is a failure here.
[ "$rc" = 77 ] && exit 1
exit $rc
