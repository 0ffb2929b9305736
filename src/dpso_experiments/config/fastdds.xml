<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS defaults for a run's processes (scripts/run sets FASTRTPS_DEFAULT_PROFILES_FILE to
     this file unless it is set already). A participant announces itself 30 times, 0.1 s apart,
     where Fast DDS's default is 5: a dozen processes starting at once on a small machine miss
     some of each other's first announcements, and without more of them they wait for the next
     periodic one (3 s). Everything else is Fast DDS's default. With localhost discovery the
     run gets fastdds_localhost.xml instead. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="dpso_run" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>30</count>
              <period><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
