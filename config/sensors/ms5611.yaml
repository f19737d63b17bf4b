# TE MEAS MS5611-01BA03 barometer as run by PX4 (OSR 1024, D2 D1 D1 D1 cycle every 10 ms).
# Every number: {value, unit, source}. Datasheet = MS5611-01BA03 datasheet.
chip: ms5611
kind: baro
description: MS5611 barometer, OSR 1024, 0.01 mbar / 0.01 degC output resolution
rate:
  value: 100
  unit: Hz
  source: "chips.md: PX4 runs a conversion every 10 ms (issue 4: baro ~100 Hz)"
dynamic_pressure_coefficient:
  value: 1.0
  unit: "1"
  source: "FPGA paper eq. 15: the full dynamic pressure 1/2 rho v^2 lowers the static pressure; lower it for a shielded port"
temperature:
  self_heating: {value: 2.0, unit: K, source: "estimate: board above ambient"}
  time_constant: {value: 60.0, unit: s, source: "estimate: thermal lag of the board"}
  noise: {value: 0.005, unit: K, source: "datasheet temperature resolution RMS at OSR 1024"}
  lsb: {value: 0.01, unit: K, source: "datasheet: TEMP in 0.01 degC (chips.md compensation)"}
pressure:
  dynamics:
    model: static
    delay: {value: 0.00228, unit: s, source: "datasheet max conversion time at OSR 1024 (2.28 ms, chips.md)"}
  bias_turn_on_sigma: {value: 50.0, unit: Pa, source: "estimate: datasheet absolute accuracy +-1.5 mbar taken as 3 sigma"}
  bias_gm_sigma: {value: 3.0, unit: Pa, source: "peers.md: AirSim baro slow Gauss-Markov drift"}
  bias_gm_tau: {value: 500.0, unit: s, source: "estimate: slow drift"}
  bias_temp_coeff: {value: 0.5, unit: Pa/K, source: "estimate: residual after the second-order compensation"}
  bias_reference_temp: {value: 20.0, unit: degC, source: "datasheet: second-order compensation reference 20 degC"}
  noise_density: {value: 0.27, unit: Pa/sqrt(Hz), source: "datasheet pressure resolution RMS 0.027 mbar at OSR 1024, at 100 Hz"}
  full_scale: {value: [10.0, 1200.0], unit: mbar, source: "datasheet operating pressure range 10 to 1200 mbar"}
  lsb: {value: 0.01, unit: mbar, source: "datasheet: P in 0.01 mbar (chips.md compensation output)"}
