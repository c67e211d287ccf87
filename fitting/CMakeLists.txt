facework_add_library(fitting
  SOURCES
    face_mesh.cc
  PUBLIC_DEPS
    facework::capture
)
