# Sanitizer and fuzzing builds (docs/security.md, "Fuzzing and sanitizers"). Every target
# of the build gets the flags, so the libraries the tests and fuzzers link are checked too.
if(PACKETGRID_SANITIZE)
    # Any undefined behaviour aborts (a test or fuzz run fails), not just a warning. The vptr
    # check (dynamic type of polymorphic objects) is left out: it nearly doubles the compile
    # time of the Beast-heavy files, and the code has no downcasts for it to check.
    add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                        -fno-sanitize=vptr -fno-omit-frame-pointer)
    add_link_options(-fsanitize=address,undefined -fno-sanitize=vptr)
endif()
if(PACKETGRID_FUZZ)
    if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
        message(FATAL_ERROR "PACKETGRID_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
    endif()
    # Coverage instrumentation for libFuzzer in every library; only the fuzz targets link
    # its main.
    add_compile_options(-fsanitize=fuzzer-no-link)
endif()
