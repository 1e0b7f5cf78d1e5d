# The services' Zenoh client configuration: deploy/zenoh/client.json5 with the router's
# Kubernetes service name (zenoh-router) in place of the compose hostname (zenoh). Each pod
# mounts its own identity from the zenoh-tls secret as identity.pem / identity-key.pem.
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
            connect_certificate: "/etc/zenoh/tls/identity.pem",
            connect_private_key: "/etc/zenoh/tls/identity-key.pem",
            enable_mtls: true,
            verify_name_on_connect: true,
          },
          rx: { max_message_size: 1048576 },
        },
      },
    }
