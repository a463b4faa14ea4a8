# The paper's own Tables I-III (ORB-SfMLearner, ICRA 2025), transcribed from
# shared/paper/ORB-SfMLearner.tex by parsing its tabular rows (values as printed).
# Units: ate_m (m, 7-DoF aligned), t_err_pct (%), r_err_deg_per_100m (deg/100m).
# `ours:` names the orbsfm run/setting a row corresponds to (soa = the paper's defaults).
table1:
  - method: "SfMLearner"
    ours: null
    ate_m: {"00": 138.02, "01": 53.71, "02": 113.91, "03": 15.24, "04": 2.65, "05": 50.99, "06": 32.07, "07": 17.83, "08": 71.67, "09": 67.48, "10": 19.77}
    t_err_pct: {"00": 27.59, "01": 16.14, "02": 19.45, "03": 13.5, "04": 3.63, "05": 10.92, "06": 11.01, "07": 12.87, "08": 13.69, "09": 16.28, "10": 9.97}
    r_err_deg_per_100m: {"00": 6.73, "01": 2.21, "02": 4.27, "03": 7.43, "04": 2.98, "05": 4.18, "06": 3.78, "07": 6.84, "08": 4.18, "09": 4.23, "10": 5.02}
  - method: "SC-SfMLearner"
    ours: baseline/none
    ate_m: {"00": 108.77, "01": 549.41, "02": 105.31, "03": 10.75, "04": 2.5, "05": 49.82, "06": 13.22, "07": 28.37, "08": 60.18, "09": 31.25, "10": 14.11}
    t_err_pct: {"00": 12.39, "01": 165.86, "02": 8.44, "03": 10.11, "04": 4.45, "05": 7.85, "06": 3.78, "07": 13.06, "08": 11.31, "09": 8.98, "10": 10.45}
    r_err_deg_per_100m: {"00": 3.73, "01": 3.04, "02": 3.11, "03": 5.42, "04": 4.12, "05": 3.3, "06": 1.84, "07": 8.75, "08": 3.56, "09": 3.07, "10": 3.73}
  - method: "Monodepth2"
    ours: null
    ate_m: {"00": 133.58, "01": 32.99, "02": 135.47, "03": 12.72, "04": 1.56, "05": 59.4, "06": 11.13, "07": 18.01, "08": 93.74, "09": 57.13, "10": 18.34}
    t_err_pct: {"00": 17.65, "01": 8.78, "02": 11.97, "03": 11.88, "04": 4.06, "05": 8.88, "06": 4.86, "07": 8.15, "08": 11.58, "09": 12.42, "10": 10.66}
    r_err_deg_per_100m: {"00": 3.79, "01": 1.16, "02": 2.16, "03": 5.99, "04": 1.49, "05": 3.95, "06": 1.56, "07": 5.14, "08": 4.0, "09": 2.72, "10": 4.53}
  - method: "TartanVO"
    ours: null
    ate_m: {"00": 63.45, "01": 70.79, "02": 67.64, "03": 7.72, "04": 2.9, "05": 54.07, "06": 24.62, "07": 19.56, "08": 59.36, "09": 31.97, "10": 25.08}
    t_err_pct: {"00": 9.94, "01": 18.87, "02": 9.87, "03": 7.16, "04": 8.08, "05": 9.4, "06": 9.5, "07": 9.78, "08": 11.43, "09": 10.03, "10": 13.41}
    r_err_deg_per_100m: {"00": 3.59, "01": 1.93, "02": 3.37, "03": 2.73, "04": 4.47, "05": 3.24, "06": 2.51, "07": 4.96, "08": 3.17, "09": 3.18, "10": 3.21}
  - method: "Ours (concatenate)"
    ours: concat/none
    ate_m: {"00": 45.85, "01": 85.99, "02": 40.63, "03": 7.07, "04": 1.92, "05": 19.48, "06": 7.95, "07": 19.08, "08": 23.25, "09": 7.88, "10": 12.64}
    t_err_pct: {"00": 5.52, "01": 17.24, "02": 4.27, "03": 8.57, "04": 2.58, "05": 3.5, "06": 3.2, "07": 8.1, "08": 5.64, "09": 5.19, "10": 7.1}
    r_err_deg_per_100m: {"00": 2.34, "01": 2.0, "02": 1.77, "03": 4.53, "04": 2.24, "05": 2.53, "06": 1.26, "07": 4.65, "08": 2.56, "09": 2.21, "10": 3.4}
  - method: "Ours (attention)"
    ours: attention/none
    ate_m: {"00": 33.45, "01": 34.24, "02": 29.73, "03": 5.06, "04": 1.84, "05": 19.53, "06": 9.26, "07": 14.12, "08": 20.66, "09": 9.26, "10": 12.39}
    t_err_pct: {"00": 5.47, "01": 10.11, "02": 4.12, "03": 7.26, "04": 2.57, "05": 4.47, "06": 4.37, "07": 7.45, "08": 6.75, "09": 5.61, "10": 8.0}
    r_err_deg_per_100m: {"00": 2.27, "01": 1.18, "02": 1.65, "03": 3.47, "04": 1.8, "05": 2.73, "06": 1.65, "07": 4.25, "08": 2.64, "09": 2.16, "10": 3.44}
  - method: "Ours (concatenate, with SOA)"
    ours: concat/soa
    ate_m: {"00": 28.62, "01": 22.63, "02": 38.27, "03": 3.38, "04": 1.95, "05": 15.65, "06": 8.01, "07": 8.3, "08": 17.84, "09": 7.88, "10": 9.6}
    t_err_pct: {"00": 5.43, "01": 5.01, "02": 4.71, "03": 5.26, "04": 2.35, "05": 3.27, "06": 2.91, "07": 3.83, "08": 5.73, "09": 4.11, "10": 5.74}
    r_err_deg_per_100m: {"00": 1.7, "01": 0.66, "02": 1.76, "03": 2.54, "04": 1.34, "05": 1.79, "06": 1.24, "07": 2.45, "08": 2.05, "09": 1.69, "10": 2.5}
  - method: "Ours (attention, with SOA)"
    ours: attention/soa
    ate_m: {"00": 34.63, "01": 17.09, "02": 43.18, "03": 3.74, "04": 2.27, "05": 15.77, "06": 7.32, "07": 3.52, "08": 17.7, "09": 7.15, "10": 10.5}
    t_err_pct: {"00": 5.23, "01": 4.47, "02": 4.66, "03": 5.76, "04": 3.29, "05": 4.05, "06": 2.97, "07": 2.39, "08": 4.88, "09": 3.85, "10": 5.98}
    r_err_deg_per_100m: {"00": 1.9, "01": 0.71, "02": 1.8, "03": 2.85, "04": 1.95, "05": 2.02, "06": 1.39, "07": 2.24, "08": 1.85, "09": 1.67, "10": 2.44}
table2:  # SOA ablation on 07 and 09 (attention PoseNet)
  - {iterations: 2, selective: true, frames: 3, ate_m: {"07": 3.52, "09": 7.15}, t_err_pct: {"07": 2.39, "09": 3.85}, r_err_deg_per_100m: {"07": 2.24, "09": 1.67}}
  - {iterations: 2, selective: false, frames: 3, ate_m: {"07": 5.56, "09": 16.01}, t_err_pct: {"07": 4.43, "09": 4.96}, r_err_deg_per_100m: {"07": 3.37, "09": 1.69}}
  - {iterations: 2, selective: true, frames: 5, ate_m: {"07": 5.29, "09": 6.81}, t_err_pct: {"07": 3.36, "09": 4.27}, r_err_deg_per_100m: {"07": 2.59, "09": 1.9}}
  - {iterations: 3, selective: true, frames: 3, ate_m: {"07": 3.52, "09": 8.75}, t_err_pct: {"07": 2.41, "09": 4.49}, r_err_deg_per_100m: {"07": 2.21, "09": 1.62}}
table3:  # vKITTI2 scenes 01 and 20; kitti = the matching KITTI sequence
  - method: "SfMLearner"
    ours: null
    ate_m:
      "01": {kitti: 35.58, clone: 35.77, fog: 24.32, morning: 35.15}
      "20": {kitti: 16.62, clone: 16.4, fog: 17.64, morning: 15.33}
    t_err_pct:
      "01": {kitti: 53.08, clone: 54.16, fog: 36.89, morning: 52.22}
      "20": {kitti: 11.27, clone: 11.75, fog: 13.95, morning: 9.68}
    r_err_deg_per_100m:
      "01": {kitti: 34.52, clone: 35.99, fog: 22.82, morning: 34.87}
      "20": {kitti: 3.51, clone: 4.58, fog: 5.26, morning: 3.96}
  - method: "SC-SfMLearner"
    ours: baseline/none
    ate_m:
      "01": {kitti: 4.62, clone: 4.58, fog: 7.59, morning: 5.58}
      "20": {kitti: 13.39, clone: 13.51, fog: 51.74, morning: 12.72}
    t_err_pct:
      "01": {kitti: 4.8, clone: 5.27, fog: 9.63, morning: 6.38}
      "20": {kitti: 11.8, clone: 9.2, fog: 33.52, morning: 9.18}
    r_err_deg_per_100m:
      "01": {kitti: 4.53, clone: 4.09, fog: 6.46, morning: 5.13}
      "20": {kitti: 3.91, clone: 1.95, fog: 7.97, morning: 1.66}
  - method: "Monodepth2"
    ours: null
    ate_m:
      "01": {kitti: 2.93, clone: 2.48, fog: 3.92, morning: 3.54}
      "20": {kitti: 7.87, clone: 8.07, fog: 12.32, morning: 14.0}
    t_err_pct:
      "01": {kitti: 4.46, clone: 3.02, fog: 4.62, morning: 3.15}
      "20": {kitti: 7.79, clone: 6.79, fog: 11.11, morning: 13.1}
    r_err_deg_per_100m:
      "01": {kitti: 3.2, clone: 2.76, fog: 5.89, morning: 3.46}
      "20": {kitti: 2.43, clone: 2.64, fog: 3.92, morning: 4.41}
  - method: "TartanVO"
    ours: null
    ate_m:
      "01": {kitti: 6.67, clone: 6.15, fog: 6.59, morning: 6.36}
      "20": {kitti: 23.65, clone: 16.25, fog: 22.37, morning: 17.56}
    t_err_pct:
      "01": {kitti: 10.12, clone: 8.83, fog: 8.28, morning: 9.44}
      "20": {kitti: 16.42, clone: 9.84, fog: 18.04, morning: 13.07}
    r_err_deg_per_100m:
      "01": {kitti: 4.49, clone: 5.37, fog: 5.54, morning: 4.84}
      "20": {kitti: 5.72, clone: 4.29, fog: 3.81, morning: 3.46}
  - method: "Ours w/o SOA"
    ours: attention/none
    ate_m:
      "01": {kitti: 2.26, clone: 2.58, fog: 5.58, morning: 6.47}
      "20": {kitti: 7.91, clone: 12.04, fog: 44.13, morning: 15.63}
    t_err_pct:
      "01": {kitti: 2.97, clone: 4.85, fog: 8.17, morning: 10.21}
      "20": {kitti: 6.35, clone: 9.13, fog: 37.15, morning: 9.68}
    r_err_deg_per_100m:
      "01": {kitti: 3.11, clone: 3.2, fog: 2.76, morning: 3.05}
      "20": {kitti: 2.48, clone: 3.59, fog: 13.39, morning: 3.64}
  - method: "Ours"
    ours: attention/soa
    ate_m:
      "01": {kitti: 1.38, clone: 1.96, fog: 1.18, morning: 1.48}
      "20": {kitti: 5.78, clone: 8.98, fog: 10.61, morning: 10.63}
    t_err_pct:
      "01": {kitti: 2.16, clone: 2.99, fog: 2.42, morning: 2.83}
      "20": {kitti: 6.33, clone: 7.47, fog: 6.63, morning: 8.59}
    r_err_deg_per_100m:
      "01": {kitti: 3.0, clone: 2.63, fog: 2.67, morning: 3.11}
      "20": {kitti: 2.22, clone: 2.6, fog: 2.64, morning: 2.82}
