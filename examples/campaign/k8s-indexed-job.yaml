# Kubernetes indexed job: pod i runs shard i of 16 into a shared volume;
# merge afterwards with `adkit montecarlo merge /data/campaign/shard-* --out /data/campaign/merged`.
apiVersion: batch/v1
kind: Job
metadata:
  name: adkit-mc
spec:
  completions: 16
  parallelism: 16
  completionMode: Indexed
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: adkit
          image: adkit:latest          # an image with the adkit binary
          command: ["sh", "-c"]
          args:
            - adkit montecarlo --scenario /data/scenario.toml --runs 2000 --seed 1
              --shard "$JOB_COMPLETION_INDEX/16" --out "/data/campaign/shard-$JOB_COMPLETION_INDEX" --quiet
          volumeMounts:
            - { name: data, mountPath: /data }
      volumes:
        - name: data
          persistentVolumeClaim: { claimName: adkit-data }
