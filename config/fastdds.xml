<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the quad_emergency graph (the launcher points FASTRTPS_DEFAULT_PROFILES_FILE
  here unless it is set already; export it yourself for nodes started with `ros2 run`).

  A reliable writer repairs a lost sample, or tells its readers that one was superseded, at
  its periodic heartbeat: 3 s by default. A reliable reader delivers in order, so a sample
  really lost would hold the later ones back that long; 50 ms bounds it. (The late landing
  spots once blamed on this were late discovery matches: docs/ros.md "Running".)
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="quad_emergency_default_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
