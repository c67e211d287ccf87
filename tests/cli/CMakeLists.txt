facework_add_test(cli cli DEPS facework::core)
target_compile_definitions(test_cli_cli PRIVATE FACEWORK_BINARY="$<TARGET_FILE:facework>")
add_dependencies(test_cli_cli facework)
