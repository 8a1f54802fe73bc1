<?xml version="1.0" encoding="UTF-8" ?>
<!-- The Fast DDS profile the package's node processes start with, unless the process has a
     profile of its own (lwa4_posture_control/nodes/dds_profile.py says when). It changes one
     timing, nothing a ROS QoS sets: a reliable writer asks its readers to acknowledge every
     0.1 s (Fast DDS's default: 3 s). A sample a starved reader missed (the recorder on a loaded
     machine) is resent within 0.1 s, and sim_arm's exit linger (0.5 s) ends once every reader
     acknowledged, instead of destroying writers whose last samples are still unrepaired. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <publisher profile_name="lwa4_posture_control_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </publisher>
</profiles>
