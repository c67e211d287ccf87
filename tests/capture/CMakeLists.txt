facework_add_test(capture session DEPS facework::capture)
facework_add_test(capture calibration_io DEPS facework::capture)
facework_add_test(capture rig_calibration DEPS facework::samples)
facework_add_test(capture media_reader DEPS facework::capture)
