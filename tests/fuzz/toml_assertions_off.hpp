#pragma once
// Force-included (-include) into the fuzz builds of the config readers, before toml++: its
// internal assertions off, as in the programs (tests/fuzz/CMakeLists.txt says why).
#define TOML_ASSERT(expr) static_cast<void>(0)
