$schema: "https://json-schema.org/draft/2020-12/schema"
title: fourdface configuration
description: >
  The configuration of the fourdface workflow after a preset has been merged over the base
  values. Preset entries are validated against the same schema with nothing required.
  Every key is required in the base file and unknown keys are errors, so a typo stops the
  workflow with a message that names it.

$defs:
  positive_int: {type: integer, minimum: 1}
  probability: {type: number, minimum: 0, maximum: 1}
  duration:
    type: object
    description: A truncated normal distribution of durations, seconds.
    properties:
      mean: {type: number, exclusiveMinimum: 0}
      sd: {type: number, minimum: 0}
      min: {type: number, exclusiveMinimum: 0}
      max: {type: number, exclusiveMinimum: 0}
    required: [mean, sd, min, max]
    additionalProperties: false
  smile_counts:
    type: array
    description: Counts of D-closed, D-open, ND-closed, ND-open smiles.
    items: {type: integer, minimum: 0}
    minItems: 4
    maxItems: 4
  number_list:
    type: array
    items: {type: number}
    minItems: 1
  bool_list:
    type: array
    items: {type: boolean}
    minItems: 1
  int_list:
    type: array
    items: {type: integer, minimum: 1}
    minItems: 1

type: object
additionalProperties: false
required: [preset, data_root, work_dir, results_dir, runs_dir, seed, chunk_frames, synth, clean, utm,
           track, register, dense, aam, curves, exp1, exp2, exp3, exp4, interactions, presets]
properties:
  preset:
    type: string
    description: Name of the preset to merge over the base values (a key of `presets`).
  data_root:
    type: [string, "null"]
    description: Data root of real captures; null for the synthetic data set.
  work_dir: {type: string, minLength: 1}
  results_dir: {type: string, minLength: 1}
  runs_dir:
    type: string
    minLength: 1
    description: Folder of the runs other than the default one (fourdface.runs).
  seed: {type: integer, minimum: 0}
  chunk_frames: {$ref: "#/$defs/positive_int"}
  synth:
    type: object
    additionalProperties: false
    required: [fps, vertices, atlas_size, views, texture_format, noise_mm, defects,
               psych_validated, psych_unvalidated,
               psych_duration_s, conversations, conversation_s, fc_duration_s,
               bc_duration_s, bc_offset_frames_60fps, annotator, duchenne]
    properties:
      fps: {type: integer, minimum: 1, maximum: 240}
      vertices: {type: integer, minimum: 300}
      atlas_size: {type: integer, minimum: 64, maximum: 16384}
      views: {enum: [2, 3]}
      texture_format: {enum: [bmp, png, jpg]}
      noise_mm: {type: number, minimum: 0}
      defects:
        type: object
        description: Expected defects of each kind per raw frame (Poisson means).
        additionalProperties: false
        required: [small_components, isolated_vertices, non_manifold_edges,
                   non_manifold_vertices, duplicate_faces, degenerate_faces, pinched_holes,
                   holes_with_faces]
        properties:
          small_components: {type: number, minimum: 0}
          isolated_vertices: {type: number, minimum: 0}
          non_manifold_edges: {type: number, minimum: 0}
          non_manifold_vertices: {type: number, minimum: 0}
          duplicate_faces: {type: number, minimum: 0}
          degenerate_faces: {type: number, minimum: 0}
          pinched_holes: {type: number, minimum: 0}
          holes_with_faces: {type: number, minimum: 0}
      psych_validated:
        type: object
        description: Validated smile counts per subject (subject name -> 4 counts).
        minProperties: 2
        additionalProperties: {$ref: "#/$defs/smile_counts"}
      psych_unvalidated:
        type: object
        description: Rejected (non-validated) smile counts per subject.
        additionalProperties: {$ref: "#/$defs/smile_counts"}
      psych_duration_s: {$ref: "#/$defs/duration"}
      conversations: {type: integer, minimum: 0}
      conversation_s: {type: number, exclusiveMinimum: 0}
      fc_duration_s: {$ref: "#/$defs/duration"}
      bc_duration_s: {$ref: "#/$defs/duration"}
      bc_offset_frames_60fps:
        type: object
        properties:
          mean: {type: number, minimum: 0}
          sd: {type: number, minimum: 0}
        required: [mean, sd]
        additionalProperties: false
      annotator:
        type: object
        description: Mean distance of each annotator error component, % IOD.
        additionalProperties: false
        required: [sequence_pct_iod, subject_pct_iod, landmark_pct_iod]
        properties:
          sequence_pct_iod: {type: number, minimum: 0}
          subject_pct_iod: {type: number, minimum: 0}
          landmark_pct_iod: {type: number, minimum: 0}
      duchenne:
        type: object
        description: The planted AU6 difference (fourdface.synth.expression.SmileDynamics).
        additionalProperties: false
        required: [scale, cheek_up_mm, cheek_forward_mm, lower_lid_up_mm,
                   non_duchenne_share, lag_s, lag_sd_s, smile_cv, subject_cv]
        properties:
          scale: {type: number, minimum: 0}
          cheek_up_mm: {type: number, minimum: 0}
          cheek_forward_mm: {type: number, minimum: 0}
          lower_lid_up_mm: {type: number, minimum: 0}
          non_duchenne_share: {type: number, minimum: 0, maximum: 1}
          lag_s: {type: number, minimum: 0}
          lag_sd_s: {type: number, minimum: 0}
          smile_cv: {type: number, minimum: 0}
          subject_cv: {type: number, minimum: 0}
  clean:
    type: object
    additionalProperties: false
    required: [small_component_fraction, uv_perimeter_threshold_scale, hole_filling,
               reject_self_intersecting_fills]
    properties:
      small_component_fraction: {$ref: "#/$defs/probability"}
      uv_perimeter_threshold_scale: {type: number, exclusiveMinimum: 0}
      hole_filling: {enum: [anchor, min_area]}
      reject_self_intersecting_fills: {type: boolean}
  utm:
    type: object
    additionalProperties: false
    required: [size, weights]
    properties:
      size: {type: integer, minimum: 16, maximum: 16384}
      weights: {enum: [uniform, cotangent]}
  track:
    type: object
    additionalProperties: false
    required:
      [method, initialisation, features, measure, coefficient, buffer, anchor, rings,
       descriptor_size]
    properties:
      method:
        enum: [descriptor, dense]
        description: The thesis's descriptor tracker, or the dense within-sequence map.
      features:
        type: array
        items: {enum: [texture, curvature]}
        minItems: 1
        uniqueItems: true
      measure: {enum: [ssd, lincomb, pca]}
      coefficient: {type: number, minimum: 0}
      buffer: {$ref: "#/$defs/positive_int"}
      anchor: {type: number, minimum: 0, maximum: 1}
      rings: {$ref: "#/$defs/positive_int"}
      descriptor_size: {type: integer, minimum: 3}
      initialisation:
        enum: [annotation, auto]
        description: >-
          The annotated frame's landmarks: the data root's annotation where there is
          one (else placed automatically), or placed automatically for every sequence.
  register:
    type: object
    additionalProperties: false
    required:
      - method
      - mask
      - mask_subject
      - mask_margin_iod
      - texture_size
      - landmarks
      - frames
      - annotation
      - spline
    properties:
      method:
        enum: [tps, dense]
        description: TPS from every frame's landmarks, or the dense map from the annotated frame.
      mask:
        type: string
        description: '"auto" or the path of a hand-made mask OBJ.'
        minLength: 1
      mask_subject:
        type: [string, "null"]
        minLength: 1
        description: >-
          Subject whose annotated frame the mask is cut from; null: the first subject of
          the manifest with a psych sequence (else with any sequence).
      mask_margin_iod: {type: number, minimum: 0}
      texture_size: {type: integer, minimum: 16, maximum: 8192}
      landmarks:
        enum: [track, truth]
        description: Tracked landmarks, or the synthetic truth (synthetic data only).
      frames:
        enum: [smiles, all]
        description: Register only the smile table's frames (what the models read), or all.
      annotation:
        enum: [subject, own]
        description: Landmarks of each annotated frame averaged over its subject's captures, or its own.
      spline:
        enum: [thin_plate, biharmonic]
        description: >-
          The kernel of the TPS registrations' landmark spline: r^2 log r (the thesis's)
          or r (the 3D biharmonic).
  dense:
    type: object
    additionalProperties: false
    required:
      - stride
      - region_iod
      - flow
      - patch_stride
      - refinement_alpha
      - refinement_iterations
      - corner_alpha
      - corner_passes
      - corner_iod
    properties:
      stride: {$ref: "#/$defs/positive_int"}
      region_iod: {type: number, exclusiveMinimum: 0}
      flow: {enum: [none, ultrafast, fast, medium]}
      patch_stride: {$ref: "#/$defs/positive_int"}
      refinement_alpha: {type: number, minimum: 0}
      refinement_iterations: {type: integer, minimum: 0}
      corner_alpha: {type: number, minimum: 0}
      corner_passes: {$ref: "#/$defs/positive_int"}
      corner_iod:
        type: array
        items: {type: number, minimum: 0}
        minItems: 2
        maxItems: 2
  aam:
    type: object
    additionalProperties: false
    required: [energy]
    properties:
      energy: {type: number, exclusiveMinimum: 0, maximum: 1}
  curves:
    type: object
    additionalProperties: false
    required: [bspline_control_points]
    properties:
      bspline_control_points: {type: integer, minimum: 4}
  exp1:
    type: object
    additionalProperties: false
    required: [degrees, n_pcs, use_mu, use_frames, nu, gamma, selection]
    properties:
      degrees: {$ref: "#/$defs/int_list"}
      n_pcs: {$ref: "#/$defs/int_list"}
      use_mu: {$ref: "#/$defs/bool_list"}
      use_frames: {$ref: "#/$defs/bool_list"}
      nu:
        type: array
        items: {type: number, exclusiveMinimum: 0, maximum: 1}
        minItems: 1
      gamma:
        type: array
        items: {type: number, exclusiveMinimum: 0}
        minItems: 1
      selection: {enum: [nested, per_subject]}
  exp2:
    type: object
    additionalProperties: false
    required: [degree, n_pcs, amplitudes, durations]
    properties:
      degree: {$ref: "#/$defs/positive_int"}
      n_pcs: {$ref: "#/$defs/positive_int"}
      amplitudes: {$ref: "#/$defs/number_list"}
      durations: {$ref: "#/$defs/number_list"}
  exp3:
    type: object
    additionalProperties: false
    required: [degree, n_pcs, k, imputation]
    properties:
      degree: {$ref: "#/$defs/positive_int"}
      n_pcs: {$ref: "#/$defs/positive_int"}
      k: {$ref: "#/$defs/positive_int"}
      imputation: {enum: [pc_by_pc, all_pcs]}
  exp4:
    type: object
    additionalProperties: false
    required: [psych_degree, convo_degree, n_pcs, k]
    properties:
      psych_degree: {$ref: "#/$defs/positive_int"}
      convo_degree: {$ref: "#/$defs/positive_int"}
      n_pcs: {$ref: "#/$defs/positive_int"}
      k: {$ref: "#/$defs/positive_int"}
  interactions:
    type: object
    additionalProperties: false
    required: [window_s, validated_only]
    properties:
      window_s: {type: number, exclusiveMinimum: 0}
      validated_only: {type: boolean}
  presets:
    type: object
    description: >
      Named sets of overrides (same keys as the base, nothing required, no nesting of
      presets).
    additionalProperties: {type: object}
