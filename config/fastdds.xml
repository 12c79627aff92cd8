<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the quad_emergency graph (the launcher points FASTRTPS_DEFAULT_PROFILES_FILE
  here unless it is set already; export it yourself for nodes started with `ros2 run`).

  A reliable writer repairs a lost sample, or tells its readers that one was superseded, at
  its periodic heartbeat: 3 s by default. A reliable reader delivers in order, so one sample
  lost in the shared-memory transport held the failure declaration or the plan request back
  for up to 3 s (0.95-2.5 s seen in launches: the landing spot that late). 50 ms bounds it.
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
