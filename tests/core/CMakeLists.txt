facework_add_test(core time_base DEPS facework::core)
facework_add_test(core trajectory DEPS facework::core)
facework_add_test(core camera DEPS facework::core Ceres::ceres opencv_calib3d)
facework_add_test(core parallel DEPS facework::core)
