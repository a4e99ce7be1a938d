mocap_add_test(simulators virtual_rig SOURCES virtual_rig_test.cc DEPS mocap::simulators)
mocap_add_test(simulators timing_model SOURCES timing_model_test.cc DEPS mocap::simulators)
