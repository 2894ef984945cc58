<?xml version="1.0" encoding="UTF-8" ?>
<!-- rfdi QoS for every service on one host: shared-memory transport only, a short participant
     lease (a dead participant is dropped after 1 s; the supervisor's heartbeat watch is what
     reacts within milliseconds) and a short shared-memory health check (100 ms): a process killed
     while it held the lock of its own port made every write to that port wait out the check
     (1 s by default) until the lease dropped the participant, and the plant's states, written to
     every reader in one call, with it (README "Measured"). Used by `rfdi run` unless told otherwise (the profile flag).
     Data-sharing delivery is off: it was on (Fast DDS's automatic choice for these bounded
     types) in lockstep runs that stalled for seconds, their receive threads busy with GAPs.
     The shared-memory segment (each participant's, which every reader of it maps) is 2 MiB: it
     holds a participant's samples until every reader has taken them, a few hundred bytes each,
     so 2 MiB is seconds of every stream a participant writes, more than the 4096 a reader's
     port queues; at 16 MiB, each service's six segments were 100 MiB of its resident memory
     (README "Memory").
     Load with the profile flag of any rfdi command (or FASTRTPS_DEFAULT_PROFILES_FILE=FILE). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>rfdi_shm</transport_id>
        <type>SHM</type>
        <segment_size>2097152</segment_size>
        <port_queue_capacity>4096</port_queue_capacity>
        <healthy_check_timeout_ms>100</healthy_check_timeout_ms>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>rfdi_udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="rfdi_participant" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>rfdi_shm</transport_id><transport_id>rfdi_udp</transport_id></userTransports>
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
