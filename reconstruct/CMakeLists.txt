# reconstruct: correspondence, triangulation, tracking, labelling, skeleton
# solving, TRC/C3D export. May use core and calib. No sources yet.
mocap_add_library(reconstruct INTERFACE DEPS mocap::core mocap::calib)
