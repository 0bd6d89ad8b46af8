<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS configuration for container networks where multicast works
     (a podman/docker bridge, one host's compose stack, a LAN): SPDP discovery
     by multicast on one interface.  From the environment (Cyclone expands
     ${VAR} here): PBD_DDS_INTERFACE, the interface (default eth0, a
     container's first interface); the domain id comes from PBD_DDS_DOMAIN
     through each service's config (dds.domain), so stacks on different
     domains share a network without seeing each other.  The service images
     use this file by default (CYCLONEDDS_URI in deploy/Containerfile). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="${PBD_DDS_INTERFACE:-eth0}"/>
      </Interfaces>
      <AllowMulticast>true</AllowMulticast>
    </General>
    <Discovery>
      <!-- A container killed without a goodbye is forgotten after this, so
           that a reliable keep-all sensor writer stops waiting for it. -->
      <LeaseDuration>2s</LeaseDuration>
    </Discovery>
  </Domain>
</CycloneDDS>
