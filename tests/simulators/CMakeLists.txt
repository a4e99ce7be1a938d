mocap_add_test(simulators virtual_rig SOURCES virtual_rig_test.cc DEPS mocap::simulators)
