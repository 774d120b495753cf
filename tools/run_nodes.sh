#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `make run`: the kinodyn nodes rrp_ik and ppr_dynamics on config/*.yaml in the foreground until
# Ctrl-C (SIGINT) or SIGTERM. With --sim (`make run-sim`) the PPR simulator ppr_sim runs too,
# feeding ppr_dynamics its joint_states. Expects the workspace environment (. tools/env.sh).
# Stopping touches only the nodes this script started, by PID: Ctrl-C reaches them from the
# terminal too (same process group), SIGTERM is passed on as SIGTERM; each exits cleanly with
# code 0 (printed), and any still running after 10 s is killed.
set -uo pipefail
cd "$(dirname "$0")/.."
lib="$(dirname "$(python -c 'from kinodyn.tools.processes import executable; print(executable("rrp_ik_node"))')")"
names=(rrp_ik_node ppr_dynamics_node)
configs=(config/rrp_ik.yaml config/ppr_dynamics.yaml)
if [ "${1:-}" = --sim ]; then
  names+=(ppr_sim_node)
  configs+=(config/ppr_dynamics.yaml)
fi
pids=()
for i in "${!names[@]}"; do
  "$lib/${names[$i]}" --ros-args --params-file "${configs[$i]}" & pids+=($!)
done
echo "kinodyn nodes running: ${names[*]} (ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}); Ctrl-C stops them" >&2
stop() {
  trap '' INT TERM
  kill "-$1" "${pids[@]}" 2>/dev/null
  for _ in $(seq 100); do
    kill -0 "${pids[@]}" 2>/dev/null || break
    sleep 0.1
  done
  kill -KILL "${pids[@]}" 2>/dev/null
  rc=0
  for i in "${!pids[@]}"; do
    wait "${pids[$i]}"; code=$?
    echo "${names[$i]} exit $code" >&2
    [ "$code" = 0 ] || rc=1
  done
  exit $rc
}
trap 'stop INT' INT
trap 'stop TERM' TERM
wait "${pids[@]}"
