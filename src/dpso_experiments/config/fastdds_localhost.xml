<?xml version="1.0" encoding="UTF-8"?>
<!-- fastdds.xml, for a run whose processes discover each other on this machine only
     (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, scripts/run's default): the same 30 initial
     announcements, then one every 0.5 s, not 3 s. A participant that joins others already past
     their initial announcements (a test phase's robots and the run's monitor, a restarted node)
     was otherwise often heard only at the old one's next periodic announcement, up to 3 s
     later. On a machine's loopback the extra announcements cost nothing; over a network (other
     discovery ranges) they would take a rate-limited link's bandwidth, so fastdds.xml keeps
     Fast DDS's period there. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="dpso_run_localhost" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>30</count>
              <period><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
