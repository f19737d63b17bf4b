# u-blox NEO-M8N GNSS receiver (Pixhawk 4 GPS module). Simple fidelity (FPGA paper eq. 16-17);
# `fidelity: constellation` selects the constellation simulator, configured by `constellation:`.
# Every number: {value, unit, source}. Datasheet = NEO-M8 data sheet (UBX-15031086).
chip: ublox_m8n
kind: gnss
description: u-blox M8N, GPS+GLONASS, NAV-PVT at 5 Hz
fidelity: simple
rate: {value: 5, unit: Hz, source: "PX4 GPS driver: 200 ms measurement period for u-blox M8 (issue 4: GNSS 5-10 Hz)"}
latency: {value: 0.11, unit: s, source: "PX4 EKF2_GPS_DELAY default 110 ms (receiver output latency)"}
acquisition_time: {value: 1.0, unit: s, source: "datasheet TTFF hot start 1 s (cold start 26 s)"}
position_gm_sigma: {value: [2.1, 2.1, 3.5], unit: m, source: "datasheet horizontal accuracy 2.5 m CEP -> 2.1 m per axis; vertical ~1.7x (estimate)"}
position_gm_tau: {value: 60.0, unit: s, source: "estimate: correlation of atmospheric/orbit errors (peers.md: PX4 GPS sim uses Gauss-Markov errors)"}
position_white_sigma: {value: [0.2, 0.2, 0.4], unit: m, source: "estimate: code noise after the receiver filter"}
velocity_white_sigma: {value: [0.05, 0.05, 0.08], unit: m/s, source: "datasheet velocity accuracy 0.05 m/s (vertical estimate)"}
velocity_gm_sigma: {value: [0.0, 0.0, 0.0], unit: m/s, source: "none: Doppler velocity errors are close to white"}
velocity_gm_tau: {value: 1.0, unit: s, source: "unused while velocity_gm_sigma is 0"}
satellites_visible: {value: 16, unit: "1", source: "estimate: GPS+GLONASS open sky"}
satellites_used: {value: 14, unit: "1", source: "estimate: GPS+GLONASS open sky"}
min_satellites: {value: 4, unit: "1", source: "3D fix needs 4 satellites (peers.md: PX4 GPS sim no fix below 4)"}
gdop: {value: 1.4, unit: "1", source: "estimate: open sky, 14 satellites"}
pdop: {value: 1.2, unit: "1", source: "estimate: open sky, 14 satellites"}
hdop: {value: 0.7, unit: "1", source: "estimate: open sky, 14 satellites"}
vdop: {value: 1.0, unit: "1", source: "estimate: open sky, 14 satellites"}
tdop: {value: 0.7, unit: "1", source: "estimate: open sky, 14 satellites"}
lat_lon_lsb: {value: 1.0e-7, unit: deg, source: "chips.md: NAV-PVT lon, lat I4 1e-7 deg"}
alt_lsb: {value: 1.0, unit: mm, source: "chips.md: NAV-PVT height I4 mm"}
vel_lsb: {value: 1.0, unit: mm/s, source: "chips.md: NAV-PVT velN/E/D I4 mm/s"}
