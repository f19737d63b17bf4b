# Per-sample label: which faults act on one published sample of one sensor.
std_msgs/Header header              # same stamp as the labelled sample
uint64 t_ns                         # sample time [ns]
string target                       # sensor instance
string quantity                     # labelled quantity
string[] fault_ids                  # active faults on this sample, empty = healthy
string[] modes                      # the modes of fault_ids, same order
