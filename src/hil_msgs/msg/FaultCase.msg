# One scheduled fault. Faults are data: the consumer (sensor node, GNSS model, bridge) applies it to
# the samples whose stamps fall inside [onset_s, onset_s + duration_s), so onset is sample-exact.
# Mode names, magnitude units and the allowed params are listed in hil_faults/README.md
# (hil_faults.models.catalog is the single source of truth).
string fault_id                     # unique id; the injector assigns one when empty
string target                       # sensor instance: imu0, mag0, baro0, gnss0, ...
string quantity                     # accel|gyro|mag|pressure|temperature|position|velocity; empty = the target's main quantity
uint8 axes_mask                     # bit0 x, bit1 y, bit2 z (sensor body axes); 0 = all axes
string layer                        # measurement | communication | receiver
string mode                         # e.g. bias, scale, drift, noise, spike, null, stuck, open, short, ...
float64 magnitude                   # the mode's impact factor (unit per mode, e.g. bias in the quantity's SI unit)
string[] param_keys                 # extra mode parameters (e.g. ber, line, byte_offset, bit_mask)
float64[] param_values              # values for param_keys, same length
string profile                      # step | ramp | sine (magnitude profile); empty = step
float64 profile_time_s              # ramp rise time or sine period [s]
float64 onset_s                     # sim time the fault starts, since campaign start [s]
float64 duration_s                  # 0 = permanent [s]
string intermittency                # none | periodic | random; empty = none
float64 period_s                    # periodic: period [s]
float64 duty                        # periodic: fraction of the period the fault is on [0..1]
float64 rate_hz                     # random: mean on/off switching rate [1/s]
uint64 seed                         # seed of the fault's own random processes
