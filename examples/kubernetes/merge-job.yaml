# Joins the shards of examples/kubernetes/eval-job.yaml into /runs/sweep/merged once that Job has
# completed. harness merge refuses shards of different runs and a run with a planned episode
# missing (a shard still failing), naming it.
apiVersion: batch/v1
kind: Job
metadata:
  name: harness-merge
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: harness:latest
          command: ["/bin/sh", "-c"]
          args:
            - exec harness merge /runs/sweep/shard-* --out /runs/sweep/merged
          volumeMounts:
            - name: runs
              mountPath: /runs
      volumes:
        - name: runs
          persistentVolumeClaim:
            claimName: harness-runs
