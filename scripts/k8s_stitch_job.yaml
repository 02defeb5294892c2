# scripts/k8s_stitch_job.yaml - stitches the tiles of k8s_render_job.yaml once it completed
# (same image, volume and settings).
apiVersion: batch/v1
kind: Job
metadata:
  name: clrt-stitch
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: clrt
          image: clrt:latest
          workingDir: /clrt
          command: ["scripts/clrt_task.sh", "stitch"]
          env:
            - {name: SCENE, value: assets/scenes/default.json}
            - {name: OUT_DIR, value: /out}
            - {name: FRAMES, value: "0:24"}
            - {name: TILES, value: 2x2}
            - {name: WIDTH, value: "1920"}
            - {name: HEIGHT, value: "1080"}
          volumeMounts:
            - {name: out, mountPath: /out}
      volumes:
        - name: out
          persistentVolumeClaim: {claimName: clrt-out}
