<?xml version="1.0" encoding="UTF-8"?>
<!-- rfdi's DDS Security governance (OMG DDS Security 1.1, as Fast DDS 2.9's builtin
     Access-Permissions plugin reads it): make-credentials.sh signs it (S/MIME) with the
     permissions CA. Only authenticated participants join (their identity certificate signed by the
     identity CA, their permissions by the permissions CA); every rfdi topic is read- and
     write-protected (a participant reads and writes only what its permissions grant), and its
     submessages (data with its payload, heartbeats, acknowledgements, gaps) are encrypted and
     authenticated per endpoint (AES-GCM), so no participant without the key reads, forges or
     replays a sample; discovery and liveliness traffic is encrypted too. Not used, being covered
     by the submessage protection: a second encryption of each payload on its own
     (data_protection_kind, which only adds to the submessage's for a sample relayed by a third
     party, and rfdi has none) and a signature on every RTPS message (rtps_protection_kind). Both
     on cost 1.6 times the step period. Domains 0 to 232: every domain id rfdi accepts. -->
<dds>
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range><min>0</min><max>232</max></id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>rfdi/*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>NONE</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
