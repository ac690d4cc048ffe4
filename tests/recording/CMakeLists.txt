# tests/recording
