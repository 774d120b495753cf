#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `make run`: the kinodyn nodes on config/*.yaml in the foreground until Ctrl-C.
# With --sim (`make run-sim`) the PPR simulator runs too, feeding ppr_dynamics its joint_states.
# Expects the workspace environment (. tools/env.sh). Ctrl-C reaches every node (same process
# group); each exits cleanly, and anything still running after 10 s is killed.
set -uo pipefail
cd "$(dirname "$0")/.."
lib="$(dirname "$(python -c 'from kinodyn.processes import executable; print(executable("rrp_ik_node"))')")"
pids=()
"$lib/rrp_ik_node" --ros-args --params-file config/rrp_ik.yaml & pids+=($!)
"$lib/ppr_dynamics_node" --ros-args --params-file config/ppr_dynamics.yaml & pids+=($!)
if [ "${1:-}" = --sim ]; then
  "$lib/ppr_sim_node" --ros-args --params-file config/ppr_dynamics.yaml & pids+=($!)
fi
echo "kinodyn nodes running (ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}); Ctrl-C stops them" >&2
stop() {
  kill -INT "${pids[@]}" 2>/dev/null
  for _ in $(seq 100); do
    kill -0 "${pids[@]}" 2>/dev/null || break
    sleep 0.1
  done
  kill -KILL "${pids[@]}" 2>/dev/null
}
trap stop INT TERM
wait "${pids[@]}"
