# scripts/k8s_render_job.yaml - a split render as a Kubernetes Indexed Job: pod i gets
# JOB_COMPLETION_INDEX=i and runs task i of clrt_task.sh (one frame, or one tile of one frame).
# completions must equal `scripts/clrt_task.sh count` for the env below (here 24 frames x 2x2
# tiles = 96; the test checks it). The image holds this checkout, built (/clrt), and the
# scene; the volume is shared by every pod (ReadWriteMany). Run, then stitch:
#   kubectl apply -f scripts/k8s_render_job.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/clrt-render
#   kubectl apply -f scripts/k8s_stitch_job.yaml
apiVersion: batch/v1
kind: Job
metadata:
  name: clrt-render
spec:
  completionMode: Indexed
  completions: 96
  parallelism: 96
  backoffLimit: 10
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: clrt
          image: clrt:latest
          workingDir: /clrt
          command: ["/bin/sh", "-c", "exec scripts/clrt_task.sh \"$JOB_COMPLETION_INDEX\""]
          env:
            - {name: SCENE, value: assets/scenes/default.json}
            - {name: OUT_DIR, value: /out}
            - {name: FRAMES, value: "0:24"}
            - {name: TILES, value: 2x2}
            - {name: WIDTH, value: "1920"}
            - {name: HEIGHT, value: "1080"}
            - {name: SPP, value: "16"}
            - {name: CLRT_ARGS, value: "--device auto"}
          resources:
            requests: {cpu: "2", memory: 4Gi}
          volumeMounts:
            - {name: out, mountPath: /out}
      volumes:
        - name: out
          persistentVolumeClaim: {claimName: clrt-out}
