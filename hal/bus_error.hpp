#pragma once
// The one exception type of the HAL: a bus that cannot be named, opened or configured. Thrown
// only while setting up (parse_bus_spec, open_port, constructors), never from send/receive.
#include <stdexcept>

namespace exc::hal {

class BusError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace exc::hal
