<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The lab's Fast DDS profile (pkg_common.runner.set_default_environment loads it unless
  FASTRTPS_DEFAULT_PROFILES_FILE is already set).

  Four settings. (1) A reliable writer re-arms its "NACK suppression" timer for every sample
  it sends to a reader in another process; with the default duration of 0 the timer fires at
  once, so every sample to every such reader wakes the participant's event thread (eleven wake-ups a
  lockstep step in this graph; py-spy put that notify in a quarter of the controller's active
  time). A timer that is still armed is not re-armed, so with 5 ms the event thread wakes at
  most every 5 ms per reader. The cost: a NACK for a sample sent less than 5-10 ms ago is
  ignored, so repairing a lost sample (reliable delivery) may take that much longer; the
  writers keep 10,000 samples, seconds of the fastest separate run.
  (2) A writer announces what it sent (a heartbeat, which readers acknowledge) with a sample
  only every so many bytes until its history is full, and otherwise every heartbeatPeriod:
  3 s by default. At shutdown each node waits until its messages are acknowledged (2 s at
  most; a recorder that lacks some fails the run), so a short run's last messages waited for
  the next periodic heartbeat and the wait timed out. 100 ms: acknowledged within it.
  (3) A reader's history holds at most Fast DDS's resource limit of 5,000 samples, whatever
  depth ROS asks for: the recorder's readers (20,000 deep, drained every 20 ms) would refuse
  or overwrite what a publisher re-sends after a stall. 20,000 lets every reader hold its depth.
  (4) A participant announces itself every 0.5 s (Fast DDS: every 3 s). A process that
  joins a running graph (param_client) should be answered at once, but often is not (about
  half the param_client calls after the first): it found the node only at the node's next
  periodic announcement, 2.2-3.3 s later, and in 3 of 12 runs of the parameter tests
  not within 10 s. With 0.5 s: 40 of 40 calls within 0.82 s, 0 of 8 runs failed. Cost: 64
  small datagrams a second per idle node on localhost, no CPU time measurable (2-4 ticks
  in 10 s either way). A subscriber killed and restarted beside a publisher hears it after
  0.12-3.13 s, as with 3 s (8 of 8 each): that wait is another one (the port it reuses);
  one that exits normally and is started again hears it after 0.12-0.65 s (8 of 8).
  The QoS policies ROS sets (reliability, durability, history, depth) still come from ROS.
  Not set: the shared-memory health check (1 s). 30 s kept a recorder stalled for 2-3 s from
  being cut off, but a subscriber restarted beside a running publisher then heard nothing
  for 20 s (docs/topics.md, "Nothing recorded is lost silently").
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="adaptive_control_lab_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>500000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="adaptive_control_lab_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
      <nackSupressionDuration>
        <sec>0</sec>
        <nanosec>5000000</nanosec>
      </nackSupressionDuration>
    </times>
  </data_writer>
  <data_reader profile_name="adaptive_control_lab_reader" is_default_profile="true">
    <topic>
      <resourceLimitsQos>
        <max_samples>20000</max_samples>
        <max_samples_per_instance>20000</max_samples_per_instance>
      </resourceLimitsQos>
    </topic>
  </data_reader>
</profiles>
