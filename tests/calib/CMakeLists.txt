mocap_add_test(calib camera_model SOURCES camera_model_test.cc DEPS mocap::calib)
mocap_add_test(calib rig SOURCES rig_test.cc DEPS mocap::calib)
