# Constellation-fidelity GNSS receiver: every key with its default value (an empty
# `constellation: {}` block in a chip file means exactly this). Copy the block into a chip file
# (config/sensors/<chip>.yaml, `fidelity: constellation`) and change what differs.
# Numbers are plain (unit in the key name) or {value, unit, source}.
constellation:
  almanac:
    file: gps_almanac_2018-02.yuma         # looked up next to the chip file, then in config/gnss/
    format: yuma                            # yuma | sem
    # The file labels week 963 (10-bit) = full week 1987 (began 2018-02-04); its toa 589824 s counts
    # from the start of that week: reference epoch 2018-02-10 19:50:24 GPS (README.md here).
    reference_epoch: "2018-02-10T19:50:24"  # GPS time; must be a week start + toa
    max_age_days: 5.0                       # |start_epoch - reference_epoch| allowed
  start_epoch: "2018-02-10T20:00:00"        # GPS time (or ...Z for UTC); the campaign overrides it
  filter: ekf                               # wls | ekf | ukf
  mask_deg: 5.0                             # a number, or [[azimuth_deg, elevation_deg], ...]
  use_unhealthy: false
  time_to_first_fix_s: 4.0                  # ADAHRS section IV: "the first 4 s, the time needed to fix"
  reacquisition_s: 1.0                      # continuous tracking before a satellite is used
  corrections: {troposphere: true, ionosphere: true}
  errors:                                   # `errors: none` switches every source off
    receiver_clock: {enabled: true, h0: 2.0e-19, h_2: 2.0e-20, bias0_sigma_s: 5.0e-7, drift0_sigma_sps: 1.0e-8}
    satellite_clock: {enabled: true, sigma_m: 1.0, tau_s: 3600.0}
    orbit: {enabled: true, sigma_rac_m: [0.6, 1.5, 0.8], tau_s: 1800.0}
    troposphere: {enabled: true, relative_humidity: 0.6, model_relative_humidity: 0.5}
    ionosphere:
      enabled: true
      alpha: [1.118e-08, -7.451e-09, -5.961e-08, 1.192e-07]
      beta: [1.167e+05, -2.294e+05, -1.311e+05, 1.049e+06]
      truth_scale: 1.5
    multipath: {enabled: true, zenith_m: 0.2, low_m: 2.5, scale_deg: 12.0, tau_s: 15.0}
    code_noise: {enabled: true, dll_bandwidth_hz: 1.0, correlator_spacing_chips: 0.5, integration_s: 0.02,
                 cn0_zenith_dbhz: 47.0, cn0_horizon_dbhz: 35.0}
    doppler: {enabled: true, sigma_hz: 0.3, ref_cn0_dbhz: 45.0}
  weighting: {sigma_zenith_m: 0.8, sigma_elevation_m: 0.6, sigma_rr_mps: 0.1}
  filter_tuning: {accel_psd_m2ps3: 1.0, init_drift_sigma_mps: 10.0, altitude_hold_sigma_m: 5.0,
                  max_dead_reckoning_s: 60.0}
