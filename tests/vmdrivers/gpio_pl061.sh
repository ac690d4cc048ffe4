# Guest script of vm_gpio_pl061: the libgpiod backend on the virt machine's PL061 (built into the
# kernel). The host answers the test's wait with a monitor system_powerdown, which pulses line 3.
#vm: --monitor-on=OCELLUS-GPIO-WAITING=system_powerdown
[ -e /dev/gpiochip0 ] || { echo "FAIL: no /dev/gpiochip0"; exit 1; }
echo "gpiochip0: $(cat /sys/bus/gpio/devices/gpiochip0/of_node/compatible 2>/dev/null | tr '\0' ' ')"
test_gpio_pl061 --button-ms 10000
rc=$?
[ "$rc" = 77 ] && exit 1
exit $rc
