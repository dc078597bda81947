# Alerts for glintd rigs (metrics: GET /metrics, docs/monitoring.md). Checked by
# `promtool check rules` and unit-tested by `promtool test rules glintd-alerts.test.yml`.
groups:
  - name: glintd
    rules:
      - alert: GlintdDown
        expr: up{job="glintd"} == 0
        for: 1m
        labels: {severity: critical}
        annotations:
          summary: "glintd on {{ $labels.rig }} is not answering /metrics"
          description: "No scrape of {{ $labels.instance }} for a minute: the daemon stopped, the host is down or the network is cut. Acknowledged photos are on its disk; a restart replays them."

      - alert: GlintdCameraDisconnected
        expr: glintd_camera_connected == 0
        for: 1m
        labels: {severity: critical}
        annotations:
          summary: "The camera of {{ $labels.rig }} is disconnected"
          description: "glintd has had no open camera for a minute; captures answer 503 camera_error. Check the cable and power; the next capture re-opens it."

      - alert: GlintdCameraErrors
        expr: increase(glintd_camera_errors_total[5m]) > 0
        labels: {severity: warning}
        annotations:
          summary: "Camera errors on {{ $labels.rig }}"
          description: "{{ $value | printf \"%.0f\" }} failed captures in the last 5 minutes (GET /api/v1/camera has the last error)."

      - alert: GlintdDiskLow
        expr: glintd_data_free_bytes < 5e9
        for: 2m
        labels: {severity: warning}
        annotations:
          summary: "Less than 5 GB free for photos on {{ $labels.rig }}"
          description: "{{ $value | humanize1024 }}B free on the data disk. At --min-free-mb glintd refuses photos (507)."

      - alert: GlintdStorageFull
        expr: increase(glintd_storage_full_total[5m]) > 0
        labels: {severity: critical}
        annotations:
          summary: "{{ $labels.rig }} is refusing photos: the disk is full"
          description: "Photos were answered 507 in the last 5 minutes; nothing already stored is lost. Free space or move the data folder."

      - alert: GlintdFitBacklog
        expr: glintd_fit_queue_depth > 8
        for: 2m
        labels: {severity: warning}
        annotations:
          summary: "The fit on {{ $labels.rig }} is falling behind"
          description: "{{ $value }} photos have waited for the fit for 2 minutes: coverage and suggestions are stale."

      - alert: GlintdFitSlow
        expr: histogram_quantile(0.95, sum by (instance, rig, le) (rate(glintd_fit_seconds_bucket[10m]))) > 2.5
        for: 10m
        labels: {severity: warning}
        annotations:
          summary: "Photo-to-fit time on {{ $labels.rig }} above 2.5 s (p95)"
          description: "The live fit's p95 over 10 minutes is {{ $value | printf \"%.2f\" }} s: the operator waits for each suggestion."

      - alert: GlintdReplayProblems
        expr: glintd_replay_problems > 0 or glintd_sessions_unopened > 0
        labels: {severity: warning}
        annotations:
          summary: "Stored photos or sessions on {{ $labels.rig }} need a person"
          description: "After a restart some stored photos could not be replayed into the fit, or a session could not be opened (GET /api/v1/health and each session's replay.problems say which). Their files are kept."

      - alert: GlintdInternalErrors
        expr: increase(glintd_handler_exceptions_total[10m]) > 0
        labels: {severity: warning}
        annotations:
          summary: "glintd on {{ $labels.rig }} answered 500"
          description: "A request failed with internal_error: a bug. The daemon goes on; its log names the route."
