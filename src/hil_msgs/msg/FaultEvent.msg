# A change in a fault's life: armed (accepted), active (window opened), inactive (window closed),
# cleared (removed), rejected (refused request).
uint8 ARMED=0
uint8 ACTIVE=1
uint8 INACTIVE=2
uint8 CLEARED=3
uint8 REJECTED=4
std_msgs/Header header
uint64 t_ns                         # sim time of the event [ns]
uint8 event
string fault_id
string detail                       # reason or description
FaultCase fault
