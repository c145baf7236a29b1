#!/usr/bin/env bash
# Re-run every measurement behind docs/FIDELITY.md; prints each command and its figures.
# Usage: bash experiments/scripts/fidelity_measurements.sh > docs/fidelity_measurements.txt
set -euo pipefail
cd "$(dirname "$0")/../.."
R() { echo; echo "\$ $*"; "$@" 2>&1 | grep -v -e '^argv' -e 'build time'; }
CLI=".venv/bin/iiwa-rl"
UPRIGHT="[0,0,0,0,0,0,0]"
PROBE_015="[0.0,0.5147,0.0,-1.4337,0.0,0.9254,0.0]"   # IK, EE 0.15 m above g_c
ABOVE_011="[0.0,0.5651,0.0,-1.4591,0.0,0.9247,0.0]"   # IK, EE 0.11 m above g_c
ABOVE_008="[0.0,0.6065,0.0,-1.4731,0.0,0.9224,0.0]"   # IK, EE 0.08 m above g_c
echo "# home pose: random-policy success per stage (200 episodes each)"
for stage in 1 2 3; do R $CLI rollout --policy random --stage $stage --episodes 200 --seed 0; done
for pose in $UPRIGHT $PROBE_015 $ABOVE_011 $ABOVE_008; do
  for stage in 1 3; do R $CLI rollout --policy random --stage $stage --episodes 200 --seed 0 --sim "home_pose=$pose"; done
done
echo; echo "# joint damping: zero torque from home (the arm falls), per-joint share of steps at the cap"
for d in 0.5 0.25 0.1 0.0; do R $CLI rollout --policy zero --episodes 3 --sim joint_damping=$d --sim max_joint_velocity=100; done
for d in 0.5 0.1 0.0; do R $CLI rollout --policy zero --episodes 3 --sim joint_damping=$d; done
echo; echo "# velocity cap and joint-limit handling under random 300 N·m torques (stage 3)"
for cap in 100 10; do R $CLI rollout --policy random --stage 3 --episodes 20 --seed 0 --sim max_joint_velocity=$cap; done
for f in 1000 10000; do R $CLI rollout --policy random --stage 3 --episodes 20 --seed 0 --sim joint_limit_force=$f; done
echo; echo "# contact ('lateral') friction only acts on floor contact: fixed low vs high friction, zero torque"
for mu in 0.5 1.2; do R $CLI rollout --policy zero --stage 3 --episodes 3 --seed 0 --sim "lateral_friction_range=[$mu,$mu]"; done
echo; echo "# the paper profile (upright start, URDF damping 0.5, 100 rad/s cap, raw velocities)"
for stage in 1 3; do R $CLI rollout --profile paper --policy random --stage $stage --episodes 200 --seed 0; done
