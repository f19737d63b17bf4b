# Ground truth of the simulated vehicle at one physics step.
# Model frames: NED world about the home point, FRD body (hil_dynamics.models.frames converts to
# REP-103 for viewer topics). SI units; the unit and frame of each field is in its name.
std_msgs/Header header              # stamp = sim time, frame_id = "ned"
uint64 t_ns                         # sim time since campaign start [ns]
float64[3] pos_ned_m                # position of the CG relative to home [m]
float64 lat_deg                     # geodetic latitude, WGS84 [deg]
float64 lon_deg                     # geodetic longitude, WGS84 [deg]
float64 alt_m                       # height above the WGS84 ellipsoid [m]
float64[3] vel_ned_mps              # velocity w.r.t. ground in NED [m/s]
float64[3] vel_frd_mps              # the same velocity in body FRD [m/s]
float64[4] quat_wxyz                # attitude, rotation body FRD -> NED, Hamilton, scalar first
float64[3] euler_rpy_rad            # roll, pitch, yaw (ZYX) derived from quat_wxyz [rad]
float64[3] omega_frd_radps          # body rates [rad/s]
float64[3] alpha_frd_radps2         # body angular acceleration [rad/s^2]
float64[3] accel_ned_mps2           # kinematic acceleration of the CG in NED [m/s^2]
float64[3] specific_force_frd_mps2  # (a - g) in body FRD: what an ideal accelerometer at the CG reads [m/s^2]
float64[3] gravity_ned_mps2         # WGS84 normal gravity at the vehicle [m/s^2]
float64[3] wind_ned_mps             # wind (steady + gust) at the vehicle [m/s]
float64[3] airspeed_frd_mps         # air-relative velocity in body FRD [m/s]
float64 ambient_temp_degc           # outside air temperature [degC]
float64 ambient_pressure_pa         # static pressure, ISA + weather offset [Pa]
float64 air_density_kgpm3           # air density [kg/m^3]
float64[3] mag_field_ned_t          # Earth magnetic field (WMM) at the vehicle [T]
bool on_ground                      # ground contact active
