facework_add_test(cli cli DEPS facework::core)
target_compile_definitions(test_cli_cli PRIVATE FACEWORK_BINARY="$<TARGET_FILE:facework>")
add_dependencies(test_cli_cli facework)

# labels convert/compare and export units (issue 7).
facework_add_test(cli labels_cli DEPS facework::segmentation)
target_compile_definitions(test_cli_labels_cli PRIVATE FACEWORK_BINARY="$<TARGET_FILE:facework>")
add_dependencies(test_cli_labels_cli facework)

# fit, pca, analyze end to end (issue 5).
facework_add_test(cli fitting_cli DEPS facework::fitting)
target_compile_definitions(test_cli_fitting_cli PRIVATE FACEWORK_BINARY="$<TARGET_FILE:facework>")
add_dependencies(test_cli_fitting_cli facework)

# train / phase / evaluate / align / synthesize (issue 6).
facework_add_test(cli hmm_cli DEPS facework::hmm facework::fitting)
target_compile_definitions(test_cli_hmm_cli PRIVATE FACEWORK_BINARY="$<TARGET_FILE:facework>")
add_dependencies(test_cli_hmm_cli facework)
