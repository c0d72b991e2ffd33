# Warnings for every packetgrid target; CI configures with -DPACKETGRID_WERROR=ON.
add_library(packetgrid_warnings INTERFACE)
target_compile_options(packetgrid_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                                                     -Wconversion -Wno-sign-conversion)
if(PACKETGRID_WERROR)
    target_compile_options(packetgrid_warnings INTERFACE -Werror)
endif()
