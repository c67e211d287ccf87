facework_add_program(bench_synth SOURCES synth_bench.cc DEPS facework::samples)
facework_add_program(bench_calibration_eval SOURCES calibration_eval.cc DEPS facework::samples)
facework_add_program(bench_detection_eval SOURCES detection_eval.cc DEPS facework::samples opencv_features2d)
facework_add_program(bench_tracking_eval SOURCES tracking_eval.cc DEPS facework::samples)
