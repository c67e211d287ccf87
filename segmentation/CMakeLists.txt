find_package(EXPAT REQUIRED)  # ELAN's EAF is XML (Debian: libexpat1-dev)

# Tiers of labelled intervals and points, and their file formats.
facework_add_library(segmentation
  SOURCES
    eaf_io.cc
    edit_commands.cc
    htk_label_io.cc
    located_json.cc
    mlf_io.cc
    phone_classes.cc
    text_decoding.cc
    textgrid_io.cc
    tier.cc
    tier_builder.cc
    tier_comparison.cc
    tier_csv_io.cc
    tier_io.cc
    tier_json_io.cc
    unit_inventory.cc
  PUBLIC_DEPS
    facework::core
  PRIVATE_DEPS
    EXPAT::EXPAT
)
