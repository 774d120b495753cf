<?xml version="1.0" encoding="UTF-8" ?>
<!--
  kinodyn's Fast DDS profile for the IK nodes (rrp_ik_node, urdf_ik_node), which point Fast DDS
  at it when nothing else configures Fast DDS (kinodyn.ros.middleware; docs/robot_stack.md).

  A solve_ik_batch answer of megabytes passes through the node's shared-memory segment (512 KiB)
  and can overwrite a small answer a client has not read yet. Fast DDS sends it again once the
  client hears of the gap: at the writer's next heartbeat, 3 s by default. Every 20 ms here.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="kinodyn_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>20000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
