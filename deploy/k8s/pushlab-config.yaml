# The services' Zenoh client configuration: deploy/zenoh/client.json5 with the router's
# Kubernetes service name (zenoh-router) in place of the compose hostname (zenoh).
apiVersion: v1
kind: ConfigMap
metadata:
  name: pushlab-zenoh
  namespace: pushlab
data:
  zenoh.json5: |
    {
      mode: "client",
      connect: { endpoints: ["tls/zenoh-router:7447"] },
      listen: { endpoints: [] },
      scouting: { multicast: { enabled: false }, gossip: { enabled: false } },
      transport: {
        link: {
          tls: {
            root_ca_certificate: "/etc/zenoh/tls/ca.pem",
            connect_certificate: "/etc/zenoh/tls/service.pem",
            connect_private_key: "/etc/zenoh/tls/service-key.pem",
            enable_mtls: true,
            verify_name_on_connect: true,
          },
        },
      },
    }
