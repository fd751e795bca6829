# A sharded campaign on Kubernetes: an Indexed Job whose pod K runs shard K
# of SHARDS (K = JOB_COMPLETION_INDEX, from 0) into a shared volume, and a
# merge Job to start once every pod has succeeded. Both run the args below,
# with the ADKIT, SHARDS and OUT of slurm-array.sh and run-local.sh: the
# study (montecarlo or sweep) first, then every argument of each shard as
# given. Keep completions and SHARDS equal (a pod whose shard index is not
# below SHARDS fails, and the merge refuses a set of another N).
#
#   kubectl apply -f examples/campaign/k8s-indexed-job.yaml -l stage=shards
#   kubectl wait --for=condition=complete --timeout=24h job/adkit-shards
#   kubectl apply -f examples/campaign/k8s-indexed-job.yaml -l stage=merge
#
# Threads per pod: RAYON_NUM_THREADS from the container's CPU limit.
# command and args stay one-line lists in JSON form (no "$(" in them, which
# Kubernetes would expand): crates/adkit-cli/tests/campaign.rs runs them.
apiVersion: batch/v1
kind: Job
metadata:
  name: adkit-shards
  labels: { app: adkit-campaign, stage: shards }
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
          env:
            - { name: ADKIT, value: "adkit" }
            - { name: SHARDS, value: "16" }
            - { name: OUT, value: "/data/campaign" }
            - name: RAYON_NUM_THREADS
              valueFrom: { resourceFieldRef: { resource: limits.cpu, divisor: "1" } }
          resources: { requests: { cpu: "4" }, limits: { cpu: "4" } }
          command: ["sh", "-c", "exec \"${ADKIT:-adkit}\" \"$@\" --shard \"$JOB_COMPLETION_INDEX/$SHARDS\" --out \"$OUT/shard-$JOB_COMPLETION_INDEX\" --quiet", "adkit-shard"]
          args: ["sweep", "/data/spec.toml", "--scenario", "/data/scenario.toml"]
          volumeMounts:
            - { name: data, mountPath: /data }
      volumes:
        - name: data
          persistentVolumeClaim: { claimName: adkit-data }
---
apiVersion: batch/v1
kind: Job
metadata:
  name: adkit-merge
  labels: { app: adkit-campaign, stage: merge }
spec:
  completions: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: adkit
          image: adkit:latest
          env:
            - { name: ADKIT, value: "adkit" }
            - { name: SHARDS, value: "16" }
            - { name: OUT, value: "/data/campaign" }
          command: ["sh", "-c", "study=$1; set --; k=0; while [ \"$k\" -lt \"$SHARDS\" ]; do set -- \"$@\" \"$OUT/shard-$k\"; k=`expr \"$k\" + 1`; done; exec \"${ADKIT:-adkit}\" \"$study\" merge \"$@\" --out \"$OUT/merged\"", "adkit-merge"]
          args: ["sweep", "/data/spec.toml", "--scenario", "/data/scenario.toml"]
          volumeMounts:
            - { name: data, mountPath: /data }
      volumes:
        - name: data
          persistentVolumeClaim: { claimName: adkit-data }
