# Overlay of compose.yaml: DDS discovery by unicast to a peer list instead of
# multicast (deploy/dds/cyclonedds-unicast.xml), the way hosts without
# multicast between them run (deploy/README.md); here the peers are the
# compose services' names.
#   podman-compose -f compose.yaml -f compose.unicast.yaml up -d
x-unicast: &unicast
  CYCLONEDDS_URI: file:///etc/pbd/dds/cyclonedds-unicast.xml
  PBD_DDS_PEER_1: perception
  PBD_DDS_PEER_2: learning
  PBD_DDS_PEER_3: motion
  PBD_DDS_PEER_4: devices
  PBD_DDS_PEER_5: gateway

services:
  perception: {environment: *unicast}
  learning: {environment: *unicast}
  motion: {environment: *unicast}
  devices: {environment: *unicast}
  gateway: {environment: *unicast}
