# Receiver state for one GNSS solution (simple or constellation fidelity).
uint8 FIX_NONE=0
uint8 FIX_DEAD_RECKONING=1
uint8 FIX_2D=2
uint8 FIX_3D=3
std_msgs/Header header
uint64 t_ns                         # solution time [ns]
string fidelity                     # simple | constellation
string receiver_filter              # none | wls | ekf | ukf
uint8 fix_type
uint8 satellites_used
uint8 satellites_visible
float32 gdop
float32 pdop
float32 hdop
float32 vdop
float32 tdop
float32 h_acc_m                     # horizontal accuracy estimate (1 sigma) [m]
float32 v_acc_m                     # vertical accuracy estimate (1 sigma) [m]
float32 s_acc_mps                   # speed accuracy estimate (1 sigma) [m/s]
float64 clock_bias_s                # estimated receiver clock bias [s]
uint8[] sv_prn                      # per satellite in view
float32[] sv_elevation_deg
float32[] sv_azimuth_deg
float32[] sv_cn0_dbhz
bool[] sv_used
bool[] sv_healthy
string[] active_faults              # receiver faults acting now
