# Script mode: writes the installed copy of a configuration file.
#
#   cmake -DIN=config/ocellus.toml -DOUT=<build>/packaging/etc/ocellus.toml
#         -DRECORDINGS=/usr/share/ocellus/recordings -P toolchains/install-config.cmake
#
# In the source tree the configs name recordings relative to config/ (input = "../tests/data/recordings/
# default"); installed, the recordings live in RECORDINGS. Every such path is rewritten; a config without
# one is copied unchanged (a warning for the default config, which must find its bundled recording).
foreach(var IN ITEMS IN OUT RECORDINGS)
    if(NOT DEFINED ${var})
        message(FATAL_ERROR "install-config.cmake: -D${var}= is required")
    endif()
endforeach()

file(READ "${IN}" text)
set(pattern "\"(\\.\\./)?tests/data/recordings/")
string(REGEX MATCHALL "${pattern}" hits "${text}")
string(REGEX REPLACE "${pattern}" "\"${RECORDINGS}/" text "${text}")
if(NOT hits AND REQUIRE_RECORDING)
    message(WARNING "install-config.cmake: ${IN} names no tests/data/recordings/ input; "
                    "the installed copy is unchanged")
endif()
file(WRITE "${OUT}" "${text}")
