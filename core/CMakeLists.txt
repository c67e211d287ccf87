configure_file(version.h.in ${PROJECT_BINARY_DIR}/core/version.h @ONLY)

facework_add_library(core
  SOURCES
    atomic_file.cc
    camera.cc
    error.cc
    job.cc
    json_reader.cc
    parallel.cc
    point_alignment.cc
    strings.cc
    time_base.cc
    trajectory.cc
    trajectory_io.cc
  PUBLIC_DEPS
    Eigen3::Eigen
    nlohmann_json::nlohmann_json
    Threads::Threads
)
