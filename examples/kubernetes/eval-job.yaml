# A sharded harness run as a Kubernetes Indexed Job: pod i runs shard i of 10 (--shard auto reads
# JOB_COMPLETION_INDEX; Kubernetes does not export the number of completions, so --shard-count
# repeats spec.completions). Every pod writes its shard to the shared volume; a pod that fails
# (evicted, OOM-killed, its node lost) is replaced by one with the same index, which finds the
# shard's run.json and finishes it with --resume. When the Job completes, apply merge-job.yaml.
#   kubectl apply -f examples/kubernetes/eval-job.yaml
#   kubectl wait --for=condition=complete job/harness-eval --timeout=24h
#   kubectl apply -f examples/kubernetes/merge-job.yaml
# The image is any image with the harness on its PATH (for example built from the repository with
# `cargo install --path harness`); the claim is a ReadWriteMany volume every node can mount.
apiVersion: batch/v1
kind: Job
metadata:
  name: harness-eval
spec:
  completionMode: Indexed
  completions: 10
  parallelism: 10
  backoffLimitPerIndex: 3
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: harness:latest
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -e
              OUT=/runs/sweep/shard-$JOB_COMPLETION_INDEX
              if [ -f "$OUT/run.json" ]; then
                exec harness --resume "$OUT" --workers 2
              fi
              exec harness --task all --runs 3 --shard auto --shard-count 10 --workers 2 --out "$OUT"
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
          volumeMounts:
            - name: runs
              mountPath: /runs
      volumes:
        - name: runs
          persistentVolumeClaim:
            claimName: harness-runs
