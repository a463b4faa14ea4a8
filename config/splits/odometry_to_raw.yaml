# KITTI odometry sequence -> the KITTI-raw drive and frame range it was cut from
# (KITTI odometry devkit readme, "Mapping to Raw Data"). Sequence 03's drive
# (2011_09_26_drive_0067) is not part of the public raw release.
# The preparation manifest uses this to record which odometry test sequences
# overlap the training drives (the paper notes 01, 02, 06, 08, 09, 10 do).
"00": {drive: 2011_10_03_drive_0027, start: 0, end: 4540}
"01": {drive: 2011_10_03_drive_0042, start: 0, end: 1100}
"02": {drive: 2011_10_03_drive_0034, start: 0, end: 4660}
"03": {drive: 2011_09_26_drive_0067, start: 0, end: 800, in_raw_release: false}
"04": {drive: 2011_09_30_drive_0016, start: 0, end: 270}
"05": {drive: 2011_09_30_drive_0018, start: 0, end: 2760}
"06": {drive: 2011_09_30_drive_0020, start: 0, end: 1100}
"07": {drive: 2011_09_30_drive_0027, start: 0, end: 1100}
"08": {drive: 2011_09_30_drive_0028, start: 1100, end: 5170}
"09": {drive: 2011_09_30_drive_0033, start: 0, end: 1590}
"10": {drive: 2011_09_30_drive_0034, start: 0, end: 1200}
