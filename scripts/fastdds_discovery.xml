<?xml version="1.0" encoding="UTF-8" ?>
<!--
  bringup gives this Fast DDS profile to every node it starts (FASTRTPS_DEFAULT_PROFILES_FILE, unless one is
  set already). Nodes started at once can miss each other's first discovery announcements (5, 100 ms apart),
  and then waited for the next periodic one (every 3 s): in 2 x 20 paper missions the first alert reached
  the planner 1163 and 1253 ms late (4-5 s of sim time at real-time factor 0, the robot standing for its plan).
  With 30 initial announcements and a 1 s period the worst of 20 was 93 ms (README, "Again after the
  moving-obstacle work").
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="nao_foql_discovery" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>30</count>
            <period>
              <sec>0</sec>
              <nanosec>100000000</nanosec>
            </period>
          </initialAnnouncements>
          <leaseAnnouncement>
            <sec>1</sec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
