# Tests of facework::segmentation. Fixtures live in tests/data/segmentation/.
set(FACEWORK_SEGMENTATION_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../data/segmentation")

facework_add_test(segmentation tier DEPS facework::segmentation)
facework_add_test(segmentation text_decoding DEPS facework::segmentation)
facework_add_test(segmentation textgrid_io DEPS facework::segmentation)
facework_add_test(segmentation textgrid_praat DEPS facework::segmentation LABELS praat)
facework_add_test(segmentation htk_label_io DEPS facework::segmentation)
facework_add_test(segmentation edit_commands DEPS facework::segmentation)
facework_add_test(segmentation label_formats DEPS facework::segmentation)
facework_add_test(segmentation tier_comparison DEPS facework::segmentation)
facework_add_test(segmentation unit_inventory DEPS facework::segmentation)
facework_add_test(segmentation malformed_input DEPS facework::segmentation)

# facework_add_test names its targets test_<module>_<name>.
foreach(name textgrid_io textgrid_praat malformed_input)
  target_compile_definitions(test_segmentation_${name} PRIVATE
    FACEWORK_SEGMENTATION_DATA_DIR="${FACEWORK_SEGMENTATION_DATA_DIR}")
endforeach()
