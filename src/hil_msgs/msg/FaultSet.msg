# All faults known to the injector (armed, active or waiting). Published latched (transient local).
std_msgs/Header header
uint32 revision                     # increments on every change
FaultCase[] faults
