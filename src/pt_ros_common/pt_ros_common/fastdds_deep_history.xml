<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS default reader and writer profiles of pt_control's recorder and test probes
     (pt_ros_common/dds_profile.py): an endpoint may hold a long backlog. With Fast DDS's
     default (5000 samples) a reader that falls more than 5000 samples behind its writer
     loses every later sample, whatever the ROS history depth, keep-all included. And a
     writer announces what it has sent every 100 ms instead of Fast DDS's 3 s, so that a
     sample a reader lost (a stopped or starved process) is sent again within a tenth of a
     second, not seconds later. Only these are set here; reliability, history and
     durability stay the ROS QoS of each endpoint. -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <data_reader profile_name="pt_control_deep_reader" is_default_profile="true">
      <topic>
        <resourceLimitsQos>
          <max_samples>200000</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>200000</max_samples_per_instance>
          <allocated_samples>100</allocated_samples>
        </resourceLimitsQos>
      </topic>
    </data_reader>
    <data_writer profile_name="pt_control_deep_writer" is_default_profile="true">
      <topic>
        <resourceLimitsQos>
          <max_samples>200000</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>200000</max_samples_per_instance>
          <allocated_samples>100</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
