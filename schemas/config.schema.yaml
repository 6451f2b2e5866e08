$schema: "https://json-schema.org/draft/2020-12/schema"
description: >-
  intrashape workflow configuration. Every key but `samples` has a default; unknown keys are
  rejected so that a typo is an error, not a silently ignored setting.
type: object
additionalProperties: false
required: [samples]
properties:
  samples:
    type: string
    description: >-
      Path of the sample sheet (TSV), relative to the working directory or, failing that, to
      the workflow's folder (so `--directory elsewhere` works with the bundled demo sheets).
  seed:
    type: integer
    description: Seed of every random step (subsampling, damage, deformation).
    default: 0
  template:
    type: string
    description: >-
      Template sample id, or `auto`: chosen by group consensus (rule choose_template, results
      in results/template/choice.tsv): the sample whose median distance to the other samples,
      each rigidly aligned to it, is smallest, i.e. the most typical and complete one; point
      counts and file sizes play no part. In a group with meshes only a mesh can be chosen.
      With restore.iterations above 1 this is the first round's template; later rounds
      match against the mean of the previous round's restored group.
    default: auto
  roi:
    description: >-
      Region of interest of the template in normalised template coordinates (centred, unit RMS
      radius): null for all, {box: {min: [...], max: [...]}} or {sphere: {center: [...], radius: r}}.
    default: null
    oneOf:
      - type: "null"
      - type: object
        additionalProperties: false
        required: [box]
        properties:
          box:
            type: object
            additionalProperties: false
            required: [min, max]
            properties:
              min: {type: array, items: {type: number}, minItems: 2, maxItems: 3}
              max: {type: array, items: {type: number}, minItems: 2, maxItems: 3}
      - type: object
        additionalProperties: false
        required: [sphere]
        properties:
          sphere:
            type: object
            additionalProperties: false
            required: [center, radius]
            properties:
              center: {type: array, items: {type: number}, minItems: 2, maxItems: 3}
              radius: {type: number, exclusiveMinimum: 0}
  resolution:
    type: object
    description: Number of template sampling points for the rough and the refined restoration.
    additionalProperties: false
    default: {}
    properties:
      low:
        description: >-
          Points of the low-resolution template (rough restoration and clustering); `auto`: a
          quarter of the high resolution, at least 100.
        oneOf:
          - {type: integer, minimum: 10}
          - {type: string, enum: [auto]}
        default: auto
      high:
        description: >-
          Points of the high-resolution template (refinement and export); `auto`: 1,000 for 2D
          outlines (resampled along the arc length, whatever the outline's own number of points)
          and 10,000 (the paper's number) for 3D surfaces, at most the 3D template's own number
          of points.
        oneOf:
          - {type: integer, minimum: 10}
          - {type: string, enum: [auto]}
        default: auto
      sample_max:
        type: integer
        minimum: 100
        description: >-
          Samples with more points are reduced to about this many after Eq. (8) and before
          alignment and matching (meshes: quadric decimation up to 100,000 triangles, vertex
          clustering beyond; 2D contours: even arc-length resampling; point clouds: seeded
          random subsampling). The paper's scans have about 500,000 points; at 20,000 one such
          scan is aligned and matched to a 10,000-point template in 8-12 s with no loss of
          correspondence accuracy (benchmarks/RESULTS_scale.md).
        default: 20000
  align:
    type: object
    description: Multi-start rigid ICP of each sample to the template (Sec. 3.2.1).
    additionalProperties: false
    default: {}
    properties:
      estimate_scale:
        type: boolean
        description: Also refine the scale during ICP (corrects the RMS scale of damaged samples).
        default: false
      symmetry:
        type: boolean
        description: >-
          Reflection-symmetry assistance (Sec. 3.2.1): detect each shape's symmetry plane (or
          axis) by mirror registration and add ICP starts that map the sample's plane onto the
          template's. For bilaterally symmetric objects such as faces.
        default: false
      trim:
        type: number
        exclusiveMinimum: 0
        maximum: 1
        description: Fraction of closest pairs kept in each ICP iteration.
        default: 0.9
      max_iter:
        type: integer
        minimum: 1
        description: ICP iterations of the final refinement.
        default: 100
  match:
    type: object
    description: Non-rigid template deformation and nearest-neighbour correspondences (Algorithm 1).
    additionalProperties: false
    default: {}
    properties:
      method:
        type: string
        enum: [auto, outline, cpd, mls, contour, none]
        description: >-
          Correspondence model. `auto`: `outline` for 2D shapes, `cpd` for 3D. `outline` (2D):
          cyclic order-preserving matching of the closed outlines by inner-distance shape
          context and turning angles, then locally rigid refinement; robust to articulation,
          rotation, mirror images, start point and density; it re-aligns the sample itself
          (a reflection included) and null points are exactly the template points whose
          counterpart lies in a gap of the outline. Deformation of the template:
          `cpd` (coherent point drift, Myronenko and Song 2010),
          `mls` (the paper's moving-least-squares affine deformation, Eq. 9, with geodesic
          weights on the template mesh and automatic control points; slower), `contour` (2D
          only: order-preserving contour matching guiding the MLS deformation with arc-length
          weights, started from CPD with the keys below, Sec. 5.1; the partners are then
          found in contour order too), or `none` (rigid only).
        default: auto
      max_distance:
        type: number
        exclusiveMinimum: 0
        description: >-
          Distance threshold, in units of the template's RMS radius: template points with no
          sample point this close are null (missing) points.
        default: 0.05
      null_margin:
        type: number
        minimum: 0
        description: >-
          Template points within this distance (RMS-radius units) of a null point become null
          too: next to a hole the nearest partner lies on the hole's rim and is wrong.
        default: 0.05
      substitute:
        type: string
        enum: [bbox, hull, template]
        description: Where null points are put in D (Sec. 3.2.2); masked RPCA ignores their values.
        default: bbox
      beta:
        type: number
        exclusiveMinimum: 0
        description: CPD kernel width (smoothness of the deformation), in RMS-radius units.
        default: 2.0
      lam:
        type: number
        exclusiveMinimum: 0
        description: >-
          CPD regularisation weight (larger is stiffer). Stiff (10) keeps the template from
          being pulled into a sample's holes, so they are found as null points; 2D contours
          with fine detail want a softer, more local fit (e.g. beta 0.5, lam 0.5).
        default: 10.0
      w:
        type: number
        minimum: 0
        exclusiveMaximum: 1
        description: CPD outlier weight.
        default: 0.1
      sigma2:
        type: [number, "null"]
        exclusiveMinimum: 0
        description: >-
          Initial CPD variance in squared RMS-radius units; null uses the standard start (the
          mean squared distance), which on pre-aligned shapes starts too coarse and often ends
          worse than rigid alignment (benchmarks/RESULTS_correspondence.md).
        default: 0.01
      max_iter:
        type: integer
        minimum: 1
        description: CPD EM iterations.
        default: 100
      max_points:
        type: integer
        minimum: 10
        description: >-
          Points of template and sample used to fit the deformation (seeded farthest-point
          subsample). More points fit finer: on the noisy face clouds the matched points lie
          1.6 % of the RMS radius from their true homologues at 4000, 2.3 % at 1500
          (benchmarks/RESULTS_generalization.md); the E-step is sparse once the GMM is narrow,
          so 4000 costs about what 1500 did before.
        default: 4000
  restore:
    type: object
    description: Masked Robust PCA restoration (Eq. 15, Algorithm 2).
    additionalProperties: false
    default: {}
    properties:
      c:
        description: >-
          c of lambda = c / sqrt(max(m, n)), m the length of a shape vector and n the number of
          samples (Sec. 3.4.2 writes c / sqrt(m); m > n for shape matrices), for the refined
          restoration of each cluster. Larger c keeps more of each sample's individual shape.
          `auto`: chosen per refinement group from `c_grid`-like candidates (0.5 to 5) by
          restoring regions held out of its most complete samples
          (intrashape.restore.choose_c).
        oneOf:
          - {type: number, exclusiveMinimum: 0}
          - {type: string, enum: [auto]}
        default: auto
      c_rough:
        type: number
        exclusiveMinimum: 0
        description: >-
          c of the rough restoration of the whole group (at both resolutions): its errors
          decide which measured points do not fit the group (corruptions, treated as missing
          by the refinement) and its shapes feed the clustering. The paper's value 1 keeps
          the estimate's rank below the number of samples, so that corruptions show.
        default: 1.0
      confidence_z:
        type: array
        items: {type: number, minimum: 0}
        minItems: 2
        maxItems: 2
        description: >-
          [low, high] in robust standard deviations of the group's errors at the same
          template point: a measured point whose rough-restoration error is below `low` is
          kept (confidence 0), above `high` replaced by the restoration (confidence 1), linear
          in between (Sec. 4.1.2; intrashape.merge.group_confidence).
        default: [3.0, 6.0]
      tol:
        type: number
        exclusiveMinimum: 0
        description: Stopping tolerance on ||D - A - E||_F / ||D||_F.
        default: 1.0e-7
      max_iter:
        type: integer
        minimum: 1
        description: Maximum ALM iterations.
        default: 1000
      max_missing_fraction:
        type: number
        minimum: 0
        maximum: 1
        description: >-
          A sample whose match leaves more of the template null is flagged: restored from the
          rest of the group but kept out of the group's own restoration and clustering.
        default: 0.5
      max_predicted_error:
        type: number
        exclusiveMinimum: 0
        description: >-
          A group-based fill (group or locally aligned) that validated with a larger error on
          held-out copies of its region (template RMS radii) is a guess of that size, however
          much better than a smooth fill it validated: it is not used (a corruption is kept as
          measured, a missing part filled smoothly from its rim) and the sample is flagged as
          not reliably restored (`flag_unreliable`), as is one whose fills used validated
          above it (`predicted_error_rms`; README, generalization benchmark).
        default: 0.1
      iterations:
        type: integer
        minimum: 1
        description: >-
          Rounds of correspondence and restoration (beyond the paper). 1: one round, the
          paper's method. With more, each round after the first matches every sample again,
          against the mean of the previous round's restored group (rule mean_template, a
          groupwise template; results/rounds/); the first round's template is `template`.
          Each round costs about one more matching of every sample; adding a scan changes the
          mean, so every correspondence after the first round reruns.
        default: 1
      merge:
        type: boolean
        description: Export the confidence-weighted merge of measured and restored points (Sec. 4.1.2) instead of the restoration alone.
        default: true
  cluster:
    type: object
    description: Hierarchical clustering of the rough restorations (Sec. 4.1).
    additionalProperties: false
    default: {}
    properties:
      linkage:
        type: string
        enum: [average, complete, single, ward, weighted]
        description: Linkage criterion over Euclidean distances.
        default: average
      n_clusters:
        type: [integer, "null"]
        minimum: 1
        description: Cut into this many clusters (used when `height` is null).
        default: 2
      height:
        type: [number, "null"]
        exclusiveMinimum: 0
        description: Cut the dendrogram at this height instead (overrides n_clusters).
        default: null
      min_cluster_size:
        type: integer
        minimum: 4
        description: >-
          A smaller cluster is enlarged bottom-up through the dendrogram for its refinement; at
          least 4, the smallest group masked RPCA restores.
        default: 4
  damage:
    type: object
    description: >-
      Seeded synthetic damage for demonstrations and evaluation: the listed samples are replaced
      in the group by damaged copies; the originals are kept aside as ground truth.
    additionalProperties: false
    default: {}
    properties:
      samples:
        type: array
        items: {type: string}
        description: Sample ids to damage.
        default: []
      fraction:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        description: Fraction of the shape's points in the cut region.
        default: 0.15
      mode:
        type: string
        enum: [cut, smooth, plane]
        description: >-
          `cut`: region removed (a hole in a mesh; in 2D a gap in the outline, so a 2D copy is
          written as an ordered contour CSV); `smooth`: refilled with a smooth patch (Fig. 6; in
          2D a smooth curve across the gap, written as a silhouette image if the input is one);
          `plane`: moved onto the bounding-box plane (Fig. 7).
        default: cut
  verify:
    type: object
    description: >-
      The verification study of Sec. 3.4.1 (target `verify_all`): complete samples of the
      high-resolution matrix get seeded damaged copies and are restored by plain RPCA (Eq. 7),
      masked RPCA (Eq. 15), the group's mean shape and PCA completion.
    additionalProperties: false
    default: {}
    properties:
      c:
        type: number
        exclusiveMinimum: 0
        description: c of lambda = c / sqrt(max(m, n)) for the plain and masked RPCA of the study.
        default: 2.0
      n_originals:
        type: integer
        minimum: 2
        description: Complete samples used as ground truth (the first ones in sheet order with no null point).
        default: 6
      n_damaged:
        type: integer
        minimum: 1
        description: Damaged copies of each original.
        default: 5
      fraction:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        description: Share of points in each copy's damaged region (0.45 is the paper's "nearly half").
        default: 0.3
      mode:
        type: string
        enum: [cut, smooth, plane]
        description: "`cut`: region missing (null points on the bounding box); `smooth`: refilled with a smooth patch; `plane`: on the bounding-box plane."
        default: cut
      variants:
        type: array
        items: {type: string, enum: [paper, held_out, isolated]}
        description: >-
          `paper`: the group holds the originals and all copies (6 + 30); `held_out`: a copy
          is restored from a group without its own original; `isolated`: without its original
          and without its sibling copies.
        default: [paper, held_out, isolated]
  c_study:
    type: object
    description: Parameter study of c in lambda = c / sqrt(max(m, n)) (Sec. 3.4.2, Fig. 9).
    additionalProperties: false
    default: {}
    properties:
      values:
        type: array
        items: {type: number, exclusiveMinimum: 0}
        minItems: 1
        description: Values of c whose restorations of the workflow's samples are drawn side by side (Fig. 9).
        default: [2.0, 1.6, 1.0]
      grid:
        type: array
        items: {type: number, exclusiveMinimum: 0}
        minItems: 2
        description: Finer grid of c for the curve of verification error against c.
        default: [0.25, 0.5, 0.75, 1.0, 1.25, 1.6, 2.0, 3.0]
  compare:
    type: object
    description: >-
      Quantitative comparison of the restored group (Sec. 5, the `compare` rule): distance
      matrix, similarity-tensor embeddings and identifiable regions (Algorithm 3).
    additionalProperties: false
    default: {}
    properties:
      linkage:
        type: string
        enum: [average, complete, single, ward, weighted]
        description: Linkage of the dendrogram that orders the distance matrix (Fig. 18).
        default: average
      components:
        type: integer
        minimum: 1
        description: >-
          q, dimension of the PCA, Tucker (ranks q+1, q+1, q) and CP embeddings (at most the
          number of samples minus 1).
        default: 5
      cp_rank:
        type: [integer, "null"]
        minimum: 1
        description: >-
          CP components of the similarity tensor; null uses 2 q, with which the CP reproduces
          the q-truncated tensor exactly (its CP rank is at most 2 q).
        default: null
      regions:
        type: object
        description: Identifiable regions (Algorithm 3, Figs. 19, 23, 24).
        additionalProperties: false
        default: {}
        properties:
          reference:
            type: string
            enum: [median, mean]
            description: >-
              Shape the displacements are measured from: the paper's mean, or the point-wise
              median (default: with the mean, the samples outside a sub-group are displaced by
              the sub-group's share of its difference and partly join its region; measured in
              benchmarks/README.md).
            default: median
          filter:
            type: string
            enum: [none, A, E]
            description: >-
              Robust PCA filter of the displacement matrix before binarisation: `A` its
              low-rank part (the paper), `E` its sparse part, `none` (default: on planted
              bulges no filter recovered the regions as well as or better than A; at c = 1 A
              stays close to D, at c = 0.5 the sub-group's bulge moves to E).
            default: none
          c:
            type: number
            exclusiveMinimum: 0
            description: lambda = c / sqrt(max(m, n)) of the RPCA filter (and of Fig. 23's comparison).
            default: 1.0
          threshold:
            type: string
            enum: [robust_z, otsu, gmm]
            description: >-
              Data-driven binarisation: `robust_z` sets a point in a sample when it exceeds the
              point's median over the samples by z robust deviations (1.4826 x the median
              absolute deviation, pooled over all points); `otsu` one global Otsu threshold;
              `gmm` a two-component Gaussian mixture of all entries.
            default: robust_z
          z:
            type: number
            exclusiveMinimum: 0
            description: Cut of `robust_z`, in robust standard deviations.
            default: 3.0
          spatial:
            type: string
            enum: [none, components, potts, potts+components]
            description: >-
              Spatial constraint on the regions (beyond the paper, its Sec. 6.2) over the
              template's neighbour graph (outline order in 2D, mesh edges in 3D):
              `components` splits every column group into connected pieces, `potts` charges
              log2(M) bits per graph edge between different groups during the co-clustering.
            default: components
          min_density:
            type: number
            minimum: 0
            maximum: 1
            description: A block is distinctive if at least this share of its entries is set...
            default: 0.5
          min_lift:
            type: number
            minimum: 1
            description: ... and its density is at least this multiple of the whole matrix's.
            default: 2.0
          min_samples:
            type: integer
            minimum: 1
            description: >-
              A region must be distinctive in at least this many samples (one sample's
              deviation is not a sub-category's region).
            default: 2
          min_points:
            type: integer
            minimum: 1
            description: >-
              ... and it must have at least this many template points (one or two points are a
              correspondence glitch or a fragment of the `components` split).
            default: 3
  groups:
    type: object
    description: >-
      Group ("tower") analysis (Sec. 4.2.2, the `groups` rule), run when the sample sheet has
      a `group` column: restoration within each group, representatives, clusters of groups,
      outliers and the site map (Figs. 15-17).
    additionalProperties: false
    default: {}
    properties:
      c:
        type: number
        exclusiveMinimum: 0
        description: >-
          c of lambda = c / sqrt(max(m, n)) of the restoration within each group's pool (and of
          the whole-set restoration it is compared with in results/groups/evaluation.tsv).
          Default 2: on the towers demo c = 1, 1.5, 2, 3 gave hole errors of 3.84, 2.17, 1.86
          and 2.14 mm within groups (README, "Towers demo").
        default: 2.0
      weight:
        type: number
        exclusiveMinimum: 0
        description: >-
          Weight of the group's own samples in its pool relative to a borrowed sample (columns
          scaled by its square root, as a weighted PCA weighs a sample). Default 1: on the
          towers demo (estimated correspondences) weights 2 and 4 made the hole errors worse
          (2.25 and 2.74 mm against 1.86 mm at c = 2); with exact correspondences and c = 1,
          weight 4 helps (tests/test_groups.py).
        default: 1.0
      min_pool:
        type: integer
        minimum: 4
        description: >-
          Usable samples a group is restored from: its own, then the samples of the nearest
          groups (by the distance of their means after the rough restoration of all samples),
          whole groups at a time, until the pool holds this many (at most the usable samples).
          A group of one keeps its shape.
        default: 12
      linkage:
        type: string
        enum: [average, complete, single, ward, weighted]
        description: Linkage of the dendrogram of the group representatives (Fig. 16).
        default: average
      n_clusters:
        type: [integer, "null"]
        minimum: 1
        description: >-
          Cut the representatives' dendrogram (outliers left out) into this many clusters (at
          most the number of inlier groups; used when `height` is null).
        default: 3
      height:
        type: [number, "null"]
        exclusiveMinimum: 0
        description: >-
          Cut it at this RMS distance between representatives instead, in the input units (mm
          for the faces); overrides n_clusters.
        default: null
      outlier_z:
        type: [number, "null"]
        exclusiveMinimum: 0
        description: >-
          A group is an outlier (no cluster) when its representative's distance to the nearest
          other one exceeds the median of these nearest-neighbour distances by this many robust
          standard deviations (1.4826 x MAD); none with fewer than 5 groups or a MAD of 0;
          null: no outliers.
        default: 3.5
      permutations:
        type: integer
        minimum: 1
        description: >-
          Seeded random relabellings (group sizes kept) of the permutation test of the
          within-group against the between-group spread (results/groups/summary.tsv).
        default: 9999
