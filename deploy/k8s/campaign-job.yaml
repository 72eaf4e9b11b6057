# A campaign as a Kubernetes Indexed Job: one pod per shard of the
# (scenario, run) pairs, each writing its report to a shared volume; then
# `bto-sim report merge /results/shard-*.json --out all.json --junit all.xml`.
# The image is the repository's Dockerfile: `docker build -t
# registry.example.com/bto-sim:latest . && docker push ...`.
apiVersion: batch/v1
kind: Job
metadata:
  name: bto-sim-campaign
spec:
  completions: 8
  parallelism: 8
  completionMode: Indexed
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: registry.example.com/bto-sim:latest
          command: ["sh", "-c"]
          # Exit 1 (a scenario missed its [expect]) is a result, not a
          # failure of the pod: the merged report decides.
          args:
            - >-
              bto-sim headless /opt/bto-sim/assets/scenarios/
              --shard $((JOB_COMPLETION_INDEX + 1))/8 --jobs 2
              --report /results/shard-$JOB_COMPLETION_INDEX.json || test $? -eq 1
          resources:
            requests: { cpu: "2", memory: 1Gi }
          volumeMounts:
            - { name: results, mountPath: /results }
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: bto-sim-results }
