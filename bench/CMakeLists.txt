facework_add_program(bench_synth SOURCES synth_bench.cc DEPS facework::samples)
