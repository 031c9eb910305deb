<?xml version="1.0" encoding="UTF-8"?>
<!-- terraloc domain governance (signed by the permissions CA: governance.p7s).
     Every participant must authenticate (PKI-DH) and hold signed permissions;
     discovery, liveliness, and every submessage (metadata and payload) of
     the terraloc_* topics are encrypted (AES-GCM). @PROTECTION@ is ENCRYPT;
     scripts/security-init --protection none signs a NONE copy (tests only).
     Domains 0..230: Cyclone 0.10 rejects ids above 230 in these documents. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>230</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>@PROTECTION@</discovery_protection_kind>
      <liveliness_protection_kind>@PROTECTION@</liveliness_protection_kind>
      <!-- NONE on purpose: with RTPS-message protection, Fast DDS 2.9 aborts under
           load (assertion in add_statistics_submessage: the encrypted message
           outgrows its buffer; terraloc-server died at 50 vehicles). Every
           submessage of the terraloc topics is still encrypted (metadata and data
           protection below), and so are discovery and liveliness. -->
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>terraloc_*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>@PROTECTION@</metadata_protection_kind>
          <data_protection_kind>@PROTECTION@</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
