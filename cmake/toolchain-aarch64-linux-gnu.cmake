# Cross build for a 64-bit Arm ECU with Debian's g++-aarch64-linux-gnu. Header-only dependencies
# (Eigen, CLI11, toml++ in header-only mode) come from the build machine's /usr/include, which is
# the same for every architecture; libraries only from the target's root. Tests run under
# qemu-user (qemu-aarch64-static with the cross libc as its root), so ctest works unchanged.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
# Never fuse a*b+c (aarch64 could, x86-64 without -mfma cannot): the same result bits on both.
set(CMAKE_CXX_FLAGS_INIT "-ffp-contract=off")
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64-static -L /usr/aarch64-linux-gnu)
