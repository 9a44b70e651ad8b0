# Everything that touches the OS (CAN ports, clocks, scheduling) arrives with the bus issue.
# The lockstep runner needs none of it: firmware and plant meet in-process.
