<?xml version="1.0" encoding="UTF-8"?>
<!-- terraloc permissions, role "server" (one signed copy per identity:
     <identity>/permissions.p7s; scripts/security-init puts the certificate subject in subject_name). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="terraloc_server_@NAME@">
      <subject_name>@SUBJECT@</subject_name>
      <validity><not_before>@NOT_BEFORE@</not_before><not_after>@NOT_AFTER@</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>230</max></id_range></domains>
        <!-- The service: every terraloc topic, both directions (also topics added later). -->
        <publish><topics><topic>terraloc_*</topic></topics></publish>
        <subscribe><topics><topic>terraloc_*</topic></topics></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
