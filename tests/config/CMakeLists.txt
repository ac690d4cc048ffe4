# tests/config: the configuration loader, its errors and the shipped config files.
ocellus_add_test(test_config SOURCES test_config.cpp LIBS ocellus_app_config LABELS unit)
