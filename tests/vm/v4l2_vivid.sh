# Guest script of test_v4l2_vivid: two vivid capture-only devices, single- and multi-planar.
vivid_params="n_devs=2 node_types=0x1,0x1 multiplanar=1,2"
load_module vivid $vivid_params || exit 1
cat > /tmp/reload-vivid.sh <<RELOAD
. /lib/ocellus-vm.sh
unload_module vivid && load_module vivid $vivid_params
RELOAD
export OCELLUS_VIVID_RELOAD="sh /tmp/reload-vivid.sh"
test_v4l2_vivid
