# Open Job Description job template: a scenegrammar batch over a manifest, split into
# chunks of files, each chunk one `scenegrammar batch --items A-B` task. Every task writes
# its own report (OUT/batch-report.items-A-B.jsonl); resume reads all of them, so a
# resubmitted job skips finished files. See docs/batch.md (AWS Deadline Cloud, OpenCue).
specificationVersion: jobtemplate-2023-09
extensions:
  - TASK_CHUNKING
name: scenegrammar batch {{RawParam.ManifestPath}}
parameterDefinitions:
  - name: ManifestPath
    type: PATH
    objectType: FILE
    dataFlow: IN
    description: A text manifest (one stage path per line, relative to the manifest) or a dataset manifest.json.
  - name: OutDir
    type: PATH
    objectType: DIRECTORY
    dataFlow: OUT
    description: Output folder on storage every host shares.
  - name: FileCount
    type: INT
    minValue: 1
    description: Files in the manifest (`scenegrammar batch MANIFEST --out OUT --dry-run` prints it).
  - name: ChunkSize
    type: INT
    minValue: 1
    default: 25
    description: Files per task.
  - name: Grammar
    type: STRING
    default: auto
    description: A grammar file, an embedded grammar name (bedroom, classroom, library) or auto.
  - name: Format
    type: STRING
    allowedValues: [usda, usdc, usdz]
    default: usda
  - name: Timeout
    type: INT
    minValue: 1
    default: 600
    description: Per-file wall-clock limit in seconds.
  - name: ScenegrammarExe
    type: STRING
    default: scenegrammar
    description: The scenegrammar binary on the workers (a path, or a name on PATH).
steps:
  - name: Convert
    parameterSpace:
      taskParameterDefinitions:
        - name: Files
          type: CHUNK[INT]
          range: "1-{{Param.FileCount}}"
          chunks:
            defaultTaskCount: "{{Param.ChunkSize}}"
            rangeConstraint: CONTIGUOUS
    script:
      actions:
        onRun:
          command: "{{Param.ScenegrammarExe}}"
          args:
            - batch
            - "{{Param.ManifestPath}}"
            - --out
            - "{{Param.OutDir}}"
            - --grammar
            - "{{Param.Grammar}}"
            - --format
            - "{{Param.Format}}"
            - --timeout
            - "{{Param.Timeout}}"
            - --items
            - "{{Task.Param.Files}}"
            - --report
            - "{{Param.OutDir}}/batch-report.items-{{Task.Param.Files}}.jsonl"
          # Exit 1 (some files failed) fails the task so the farm shows it; the report
          # names the files and the finished ones are skipped on a retry.
