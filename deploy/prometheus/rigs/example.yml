# One entry per rig: its glintd address and a `rig` label the alerts and the dashboard use.
# glintd binds 127.0.0.1 unless started with --bind; a rig watched from another host needs
# --bind (and tokens with --read-requires-token, or a firewall).
- targets: ['127.0.0.1:8321']
  labels:
    rig: bench-1
