# Unit tests of glintd-alerts.yml: `promtool test rules glintd-alerts.test.yml`. Each alert
# fires on the series that should raise it, and stays quiet on a healthy rig.
rule_files:
  - glintd-alerts.yml
evaluation_interval: 15s

tests:
  # A healthy rig: scraped, camera open, disk free, nothing queued, no errors.
  - interval: 15s
    input_series:
      - series: 'up{job="glintd", instance="rig-a:8321", rig="a"}'
        values: '1x40'
      - series: 'glintd_camera_connected{job="glintd", instance="rig-a:8321", rig="a"}'
        values: '1x40'
      - series: 'glintd_camera_errors_total{job="glintd", instance="rig-a:8321", rig="a"}'
        values: '0x40'
      - series: 'glintd_data_free_bytes{job="glintd", instance="rig-a:8321", rig="a"}'
        values: '4e10x40'
      - series: 'glintd_storage_full_total{job="glintd", instance="rig-a:8321", rig="a"}'
        values: '0x40'
      - series: 'glintd_fit_queue_depth{job="glintd", instance="rig-a:8321", rig="a"}'
        values: '0 1 0 2 0 1 0x34'
      - series: 'glintd_replay_problems{job="glintd", instance="rig-a:8321", rig="a"}'
        values: '0x40'
      - series: 'glintd_sessions_unopened{job="glintd", instance="rig-a:8321", rig="a"}'
        values: '0x40'
      - series: 'glintd_handler_exceptions_total{job="glintd", instance="rig-a:8321", rig="a"}'
        values: '0x40'
    alert_rule_test:
      - {eval_time: 10m, alertname: GlintdDown, exp_alerts: []}
      - {eval_time: 10m, alertname: GlintdCameraDisconnected, exp_alerts: []}
      - {eval_time: 10m, alertname: GlintdCameraErrors, exp_alerts: []}
      - {eval_time: 10m, alertname: GlintdDiskLow, exp_alerts: []}
      - {eval_time: 10m, alertname: GlintdStorageFull, exp_alerts: []}
      - {eval_time: 10m, alertname: GlintdFitBacklog, exp_alerts: []}
      - {eval_time: 10m, alertname: GlintdReplayProblems, exp_alerts: []}
      - {eval_time: 10m, alertname: GlintdInternalErrors, exp_alerts: []}

  # A rig that stops answering: pending for the first minute, then firing.
  - interval: 15s
    input_series:
      - series: 'up{job="glintd", instance="rig-b:8321", rig="b"}'
        values: '1 1 1 1 0x20'
    alert_rule_test:
      - {eval_time: 1m30s, alertname: GlintdDown, exp_alerts: []}
      - eval_time: 2m30s
        alertname: GlintdDown
        exp_alerts:
          - exp_labels: {severity: critical, job: glintd, instance: "rig-b:8321", rig: b}
            exp_annotations:
              summary: "glintd on b is not answering /metrics"
              description: "No scrape of rig-b:8321 for a minute: the daemon stopped, the host is down or the network is cut. Acknowledged photos are on its disk; a restart replays them."

  # The camera unplugged, with failed captures meanwhile.
  - interval: 15s
    input_series:
      - series: 'glintd_camera_connected{job="glintd", instance="rig-a:8321", rig="a"}'
        values: '1 1 0x20'
      - series: 'glintd_camera_errors_total{job="glintd", instance="rig-a:8321", rig="a"}'
        values: '0 0 1 2 3 3x16'
    alert_rule_test:
      - eval_time: 2m
        alertname: GlintdCameraDisconnected
        exp_alerts:
          - exp_labels: {severity: critical, job: glintd, instance: "rig-a:8321", rig: a}
            exp_annotations:
              summary: "The camera of a is disconnected"
              description: "glintd has had no open camera for a minute; captures answer 503 camera_error. Check the cable and power; the next capture re-opens it."
      - eval_time: 2m
        alertname: GlintdCameraErrors
        exp_alerts:
          - exp_labels: {severity: warning, job: glintd, instance: "rig-a:8321", rig: a}
            exp_annotations:
              summary: "Camera errors on a"
              description: "3 failed captures in the last 5 minutes (GET /api/v1/camera has the last error)."

  # The disk filling up until photos are refused.
  - interval: 15s
    input_series:
      - series: 'glintd_data_free_bytes{job="glintd", instance="rig-a:8321", rig="a"}'
        values: '6e9 4e9x20'
      - series: 'glintd_storage_full_total{job="glintd", instance="rig-a:8321", rig="a"}'
        values: '0x10 1 2x10'
    alert_rule_test:
      - {eval_time: 1m, alertname: GlintdDiskLow, exp_alerts: []}
      - eval_time: 3m
        alertname: GlintdDiskLow
        exp_alerts:
          - exp_labels: {severity: warning, job: glintd, instance: "rig-a:8321", rig: a}
            exp_annotations:
              summary: "Less than 5 GB free for photos on a"
              description: "3.725GiB free on the data disk. At --min-free-mb glintd refuses photos (507)."
      - eval_time: 3m
        alertname: GlintdStorageFull
        exp_alerts:
          - exp_labels: {severity: critical, job: glintd, instance: "rig-a:8321", rig: a}
            exp_annotations:
              summary: "a is refusing photos: the disk is full"
              description: "Photos were answered 507 in the last 5 minutes; nothing already stored is lost. Free space or move the data folder."

  # A fit that falls behind, and one that is slow.
  - interval: 15s
    input_series:
      - series: 'glintd_fit_queue_depth{job="glintd", instance="rig-a:8321", rig="a"}'
        values: '2 5 9 12+1x20'
      - series: 'glintd_fit_seconds_bucket{job="glintd", instance="rig-a:8321", rig="a", le="1"}'
        values: '0x100'
      - series: 'glintd_fit_seconds_bucket{job="glintd", instance="rig-a:8321", rig="a", le="5"}'
        values: '0+1x100'
      - series: 'glintd_fit_seconds_bucket{job="glintd", instance="rig-a:8321", rig="a", le="+Inf"}'
        values: '0+1x100'
    alert_rule_test:
      - {eval_time: 1m, alertname: GlintdFitBacklog, exp_alerts: []}
      - eval_time: 3m
        alertname: GlintdFitBacklog
        exp_alerts:
          - exp_labels: {severity: warning, job: glintd, instance: "rig-a:8321", rig: a}
            exp_annotations:
              summary: "The fit on a is falling behind"
              description: "21 photos have waited for the fit for 2 minutes: coverage and suggestions are stale."
      - eval_time: 21m
        alertname: GlintdFitSlow
        exp_alerts:
          - exp_labels: {severity: warning, instance: "rig-a:8321", rig: a}
            exp_annotations:
              summary: "Photo-to-fit time on a above 2.5 s (p95)"
              description: "The live fit's p95 over 10 minutes is 4.80 s: the operator waits for each suggestion."

  # A replay that left photos, and a session that could not be opened.
  - interval: 15s
    input_series:
      - series: 'glintd_replay_problems{job="glintd", instance="rig-a:8321", rig="a"}'
        values: '0 0 1x10'
      - series: 'glintd_sessions_unopened{job="glintd", instance="rig-b:8321", rig="b"}'
        values: '1x12'
      - series: 'glintd_handler_exceptions_total{job="glintd", instance="rig-a:8321", rig="a"}'
        values: '0 0 0 1x10'
    alert_rule_test:
      - eval_time: 1m
        alertname: GlintdReplayProblems
        exp_alerts:
          - exp_labels: {severity: warning, job: glintd, instance: "rig-a:8321", rig: a}
            exp_annotations:
              summary: "Stored photos or sessions on a need a person"
              description: "After a restart some stored photos could not be replayed into the fit, or a session could not be opened (GET /api/v1/health and each session's replay.problems say which). Their files are kept."
          - exp_labels: {severity: warning, job: glintd, instance: "rig-b:8321", rig: b}
            exp_annotations:
              summary: "Stored photos or sessions on b need a person"
              description: "After a restart some stored photos could not be replayed into the fit, or a session could not be opened (GET /api/v1/health and each session's replay.problems say which). Their files are kept."
      - eval_time: 2m
        alertname: GlintdInternalErrors
        exp_alerts:
          - exp_labels: {severity: warning, job: glintd, instance: "rig-a:8321", rig: a}
            exp_annotations:
              summary: "glintd on a answered 500"
              description: "A request failed with internal_error: a bug. The daemon goes on; its log names the route."
