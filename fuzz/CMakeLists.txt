# libFuzzer targets, one per parser of outside input (clang only).
# scripts/test.sh runs each for a bounded number of inputs.
mocap_add_fuzzer(htr SOURCES htr_fuzzer.cc DEPS mocap::core)
mocap_add_fuzzer(bvh SOURCES bvh_fuzzer.cc DEPS mocap::core)
mocap_add_fuzzer(asf_amc SOURCES asf_amc_fuzzer.cc DEPS mocap::core)
mocap_add_fuzzer(label_csv SOURCES label_csv_fuzzer.cc DEPS mocap::core)
mocap_add_fuzzer(detections SOURCES detections_fuzzer.cc DEPS mocap::capture)
mocap_add_fuzzer(calib_files SOURCES calib_files_fuzzer.cc DEPS mocap::calib)
mocap_add_fuzzer(trc SOURCES trc_fuzzer.cc DEPS mocap::reconstruct)
mocap_add_fuzzer(c3d SOURCES c3d_fuzzer.cc DEPS mocap::reconstruct)
mocap_add_fuzzer(marker_set SOURCES marker_set_fuzzer.cc DEPS mocap::reconstruct)
mocap_add_fuzzer(ps3eye_payload SOURCES ps3eye_payload_fuzzer.cc DEPS mocap::capture)
mocap_add_fuzzer(json_text SOURCES json_text_fuzzer.cc DEPS mocap::reconstruct)
mocap_add_fuzzer(live_request SOURCES live_request_fuzzer.cc DEPS mocap::live)
