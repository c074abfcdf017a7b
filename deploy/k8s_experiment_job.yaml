# Kubernetes Indexed Job: one nbvgrasp experiment shard per completion index (deploy/README.md).
#
#   kubectl apply -f deploy/k8s_experiment_job.yaml
#   kubectl wait --for=condition=complete job/nbvgrasp-paper-table2 --timeout=24h
#
# Index i (JOB_COMPLETION_INDEX, 0-based, set by Kubernetes) runs `--shard (i+1)/N` with
# N = spec.completions. Every pod writes <experiment>.shard-k-of-N.jsonl into the shared volume, so
# pods never append to the same file; a restarted pod resumes where its shard stopped.
apiVersion: batch/v1
kind: Job
metadata:
  name: nbvgrasp-paper-table2
spec:
  completionMode: Indexed
  completions: 20          # N: keep equal to SHARDS below
  parallelism: 20
  backoffLimit: 60         # restarts resume, so retries are cheap
  template:
    spec:
      restartPolicy: OnFailure
      terminationGracePeriodSeconds: 120   # SIGTERM: the trial in flight finishes and is written
      containers:
        - name: nbvgrasp
          image: registry.example.com/nbvgrasp:latest   # an image with nbvgrasp and its data/ folder
          env:
            - name: SHARDS
              value: "20"
            - name: SPEC
              value: /opt/nbvgrasp/benchmarks/paper_table2.yaml
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec nbvgrasp --json experiment --config "$SPEC" --out /shared/results
              --shard "$((JOB_COMPLETION_INDEX + 1))/$SHARDS" --jobs 2
          resources:
            requests: {cpu: "2", memory: 4Gi}
            limits: {cpu: "2", memory: 4Gi}
          volumeMounts:
            - name: results
              mountPath: /shared
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: nbvgrasp-results   # ReadWriteMany (NFS, CephFS, ...): every pod writes here
