<?xml version="1.0" encoding="UTF-8" ?>
<!-- rfdi QoS for every service on one host over UDPv4 on the loopback only: no shared memory and
     no discovery server (multicast discovery, as deploy/dds/local.xml). For watching rfdi on the
     wire: with local.xml every service offers shared memory, and Fast DDS then sends one
     process's endpoint announcements and reliable samples to another through it; a capture of
     the network (tshark) sees the participants' announcements and the heartbeats (best-effort,
     sent over UDP too), but no topic name, no type name and no other sample. With this profile
     every announcement and every sample is a UDP datagram to 127.0.0.1
     (outside_test.Outside.TsharkSeesEveryTopicWithItsType; README "Watching rfdi with DDS
     tools"). It costs more CPU per sample than shared memory: for captures and tools, lockstep
     at least; realtime at 1 kHz on a small machine may not keep its pace. The participant's
     lease and the endpoint QoS are local.xml's (the endpoint profiles below are copied from it).
     Give it to every rfdi command of the run (the profile flag of rfdi run, alerts, ack, inject). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>rfdi_udp_local</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="rfdi_participant" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>rfdi_udp_local</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
          <leaseDuration><sec>1</sec><nanosec>0</nanosec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <!-- Streams (state, torque, residual, signature, status, truth): reliable, 1 s of history at 1 kHz (longer histories make every write of a reliable writer with a lagging reader slower).
         A sample sent is not resent on a NACK for 10 ms (nackSupressionDuration): with Fast DDS's
         0, each sample sent re-armed a timer per reader that fired at once, one wake-up of the
         writer's event thread per sample (README "CPU per step"); a repair waits for the next
         heartbeat (50 ms) anyway. -->
    <data_writer profile_name="stream_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1000</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <times>
        <initialHeartbeatDelay><sec>0</sec><nanosec>1000000</nanosec></initialHeartbeatDelay>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
        <nackResponseDelay><sec>0</sec><nanosec>0</nanosec></nackResponseDelay>
        <nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration>
      </times>
    </data_writer>
    <data_reader profile_name="stream_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1000</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <initialAcknackDelay><sec>0</sec><nanosec>0</nanosec></initialAcknackDelay>
        <heartbeatResponseDelay><sec>0</sec><nanosec>0</nanosec></heartbeatResponseDelay>
      </times>
    </data_reader>
    <!-- A realtime run's stream readers that feed a service's step (not the recorder's): best effort,
         the writers stay reliable. A sample repaired a writer heartbeat later is useless to a 1 kHz
         loop, which skips to the newest step after a gap; the recorder's readers stay reliable. -->
    <data_reader profile_name="realtime_stream_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1000</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <!-- The state stream, as the other streams. It offered a 50 ms deadline, which the supervisor
         requested; nothing read its status (the supervisor times the stream itself), and Fast DDS
         2.9 re-arms a deadline's timer on every sample, waking the event thread of the plant and
         of the supervisor at every step (README "CPU per step"). -->
    <data_writer profile_name="state_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1000</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <times>
        <initialHeartbeatDelay><sec>0</sec><nanosec>1000000</nanosec></initialHeartbeatDelay>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
        <nackResponseDelay><sec>0</sec><nanosec>0</nanosec></nackResponseDelay>
        <nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration>
      </times>
    </data_writer>
    <data_reader profile_name="state_watch_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1000</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <initialAcknackDelay><sec>0</sec><nanosec>0</nanosec></initialAcknackDelay>
        <heartbeatResponseDelay><sec>0</sec><nanosec>0</nanosec></heartbeatResponseDelay>
      </times>
    </data_reader>
    <!-- Events (detection, diagnosis, accommodation, alert; operator ack, injection): reliable,
         transient-local, the last sample of each instance kept for late joiners. -->
    <data_writer profile_name="event_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <!-- One sample per instance (alert id, diagnosis index, command seq, service name); Fast
             DDS's default of 10 instances would refuse the eleventh alert. -->
        <resourceLimitsQos>
          <max_samples>100000</max_samples>
          <max_instances>100000</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>64</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <times>
        <initialHeartbeatDelay><sec>0</sec><nanosec>1000000</nanosec></initialHeartbeatDelay>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
        <nackResponseDelay><sec>0</sec><nanosec>0</nanosec></nackResponseDelay>
        <nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration>
      </times>
    </data_writer>
    <data_reader profile_name="event_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <!-- One sample per instance (alert id, diagnosis index, command seq, service name); Fast
             DDS's default of 10 instances would refuse the eleventh alert. -->
        <resourceLimitsQos>
          <max_samples>100000</max_samples>
          <max_instances>100000</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>64</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <initialAcknackDelay><sec>0</sec><nanosec>0</nanosec></initialAcknackDelay>
        <heartbeatResponseDelay><sec>0</sec><nanosec>0</nanosec></heartbeatResponseDelay>
      </times>
    </data_reader>
    <!-- Heartbeats on rfdi/health, one instance per service, volatile. Read best-effort: a beat
         is superseded by the next one 10 ms later, so resending a lost one is worthless; and a
         reliable keyed writer whose readers fell behind answered their NACKs with GAPs of
         hundreds of replaced samples, which Fast DDS 2.9 processes one sequence number at a
         time: a reader's receive thread (the plant's, in one long lockstep run) was kept busy
         for seconds. Written by a reliable writer all the same: Fast DDS 2.9.1 sends a
         best-effort writer's samples to a reader on the same host over both shared memory and
         UDP (it gives only reliable writers the filter that keeps the cheapest locator), and a
         reliable writer with best-effort readers sends no repair, acknowledgement or periodic
         heartbeat; its piggy-backed heartbeat is off. That took the realtime system's CPU per
         step down by a tenth (README "CPU per step"). A late joiner sees every service within
         one heartbeat period. -->
    <data_writer profile_name="health_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>1000</max_samples>
          <max_instances>1000</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
    </data_writer>
    <data_reader profile_name="health_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>1000</max_samples>
          <max_instances>1000</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
  </profiles>
</dds>
