# Alert rules for emotion-server and emotion-web (docs/operations.md, "Metrics": what each one
# means and what to do). Loaded by prometheus-clinic.yml and prometheus-group.yml; every metric
# named here is one the programs export (tests/server/metrics_test.cpp checks).
groups:
  - name: emotion
    rules:
      - alert: EmotionDown
        expr: up{job=~"emotion-server|emotion-web"} == 0
        for: 1m
        labels:
          severity: page
        annotations:
          summary: "{{ $labels.job }} on {{ $labels.instance }} does not answer its metrics"
      - alert: EmotionStorageFailing
        expr: increase(emotion_storage_errors_total[5m]) > 0
        labels:
          severity: page
        annotations:
          summary: "{{ $labels.instance }}: storage fails ({{ $labels.part }}); agents keep their frames until it works again"
      - alert: EmotionWriterBehind
        expr: emotion_writer_queue_frames > 100000
        for: 2m
        labels:
          severity: page
        annotations:
          summary: "{{ $labels.instance }}: {{ $value }} frames wait to be stored; at 1000000 new frames are refused"
      - alert: EmotionCommitsSlow
        expr: histogram_quantile(0.99, sum by (instance, le) (rate(emotion_writer_commit_seconds_bucket[5m]))) > 0.5
        for: 10m
        labels:
          severity: ticket
        annotations:
          summary: "{{ $labels.instance }}: one commit in a hundred takes over 0.5 s; acks, and so the agents' spools, lag"
      - alert: EmotionLeasesLost
        expr: increase(emotion_lease_events_total{event="lost"}[10m]) > 0
        labels:
          severity: ticket
        annotations:
          summary: "{{ $labels.instance }} lost sessions to another replica or to the database; their agents reconnected"
      - alert: EmotionLeaseRenewalsStopped
        expr: emotion_leases_held > 0 and increase(emotion_lease_events_total{event="renewed"}[1m]) == 0
        for: 1m
        labels:
          severity: page
        annotations:
          summary: "{{ $labels.instance }} holds leases it has not renewed for a minute"
      - alert: EmotionSignInFlood
        expr: sum by (instance) (rate(emotion_sign_ins_total{outcome=~"refused|throttled"}[5m])) > 1
        for: 5m
        labels:
          severity: ticket
        annotations:
          summary: "{{ $labels.instance }}: over one refused log-in a second for five minutes: someone may be guessing passwords"
      - alert: EmotionWatchersBehind
        expr: rate(emotion_frames_total{stage="dropped_for_watcher"}[5m]) > 50
        for: 10m
        labels:
          severity: ticket
        annotations:
          summary: "{{ $labels.instance }}: watchers lose {{ $value }} frames a second: their network, or the server's processor"
      - alert: EmotionPortalErrors
        expr: sum by (instance) (rate(emotion_web_requests_total{code=~"5.."}[5m])) > 0.1
        for: 5m
        labels:
          severity: ticket
        annotations:
          summary: "{{ $labels.instance }}: the portal answers errors; its log says which pages"
