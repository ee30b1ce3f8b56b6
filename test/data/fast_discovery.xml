<?xml version="1.0" encoding="UTF-8" ?>
<!-- The tests' Fast DDS participants (test/conftest.py): each announces itself every 0.25 s
     instead of every 3 s once its five initial announcements are out.  When those are missed,
     as happens on a busy machine, a node started for a test is otherwise found up to 3 s late,
     in every test that starts one.  Nothing else differs from Fast DDS's defaults. -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="cable_buoy_tests" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>250000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
