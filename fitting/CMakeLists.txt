facework_add_library(fitting
  SOURCES
    candide_model.cc
    face_mesh.cc
    head_pose.cc
  PUBLIC_DEPS
    facework::capture
)
