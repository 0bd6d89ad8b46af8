<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS configuration for networks without multicast (Kubernetes pod
     networks, clouds, hosts across routers): unicast discovery to a fixed
     list of peers.  From the environment (Cyclone expands ${VAR} here):
       PBD_DDS_INTERFACE  interface (default eth0)
       PBD_DDS_PEER_1..8  host names or addresses of the machines (or
                          Kubernetes Services, deploy/k8s/) that run pbd
                          services; unset ones default to localhost, so one
                          list fits one to eight hosts.  Include this host
                          (its own health check finds its service that way).
     The domain id comes from PBD_DDS_DOMAIN through each service's config.
     Unicast discovery probes each peer on the ports of participant indices
     0..MaxAutoParticipantIndex: a host runs at most that many pbd processes
     (services, health checks and pbdctl included) per domain. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="${PBD_DDS_INTERFACE:-eth0}"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
      <Peers>
        <Peer Address="${PBD_DDS_PEER_1:-localhost}"/>
        <Peer Address="${PBD_DDS_PEER_2:-localhost}"/>
        <Peer Address="${PBD_DDS_PEER_3:-localhost}"/>
        <Peer Address="${PBD_DDS_PEER_4:-localhost}"/>
        <Peer Address="${PBD_DDS_PEER_5:-localhost}"/>
        <Peer Address="${PBD_DDS_PEER_6:-localhost}"/>
        <Peer Address="${PBD_DDS_PEER_7:-localhost}"/>
        <Peer Address="${PBD_DDS_PEER_8:-localhost}"/>
      </Peers>
      <LeaseDuration>2s</LeaseDuration>
    </Discovery>
  </Domain>
</CycloneDDS>
