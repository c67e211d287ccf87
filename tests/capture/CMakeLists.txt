facework_add_test(capture session DEPS facework::capture)
facework_add_test(capture calibration_io DEPS facework::capture)
