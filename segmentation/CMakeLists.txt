# Tiers of labelled intervals and points, and their file formats.
facework_add_library(segmentation
  SOURCES
    htk_label_io.cc
    text_decoding.cc
    textgrid_io.cc
    tier.cc
  PUBLIC_DEPS
    facework::core
)
