facework_add_library(cli
  SOURCES
    calibrate_command.cc
    capture_commands.cc
    command.cc
    export_command.cc
    fitting_commands.cc
    hmm_commands.cc
    check_command.cc
    labels_command.cc
    progress_bar.cc
    run_command.cc
    synth_command.cc
  PUBLIC_DEPS
    facework::samples
    facework::hmm
    CLI11::CLI11
)

facework_add_program(facework SOURCES main.cc DEPS facework::cli)
