# The install layout, the systemd unit and the .deb (cmake/install.cmake, packaging/). Each test
# stages into a temporary directory of its own; none touches this machine's /etc, /usr or dpkg.
# A cross build (the aarch64 ECU preset): the installed programs run under its emulator, and the
# .deb is the target's architecture.
list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " pkg_emulator)
set(pkg_arch "")
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR STREQUAL "aarch64")
  set(pkg_arch arm64)
endif()
# RESOURCE_LOCK: each runs cmake --install on the same build tree (its install_manifest.txt),
# so two at once race (package_install_layout failed beside another in parallel runs).
foreach(t install_layout unit_verifies deb_installs_and_removes)
  add_test(NAME package_${t} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/${t}.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(package_${t} PROPERTIES TIMEOUT 120 RESOURCE_LOCK exc_build_install_manifest
                       ENVIRONMENT "EXC_PKG_EMULATOR=${pkg_emulator};EXC_PKG_ARCH=${pkg_arch}")
endforeach()
