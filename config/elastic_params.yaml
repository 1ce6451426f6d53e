# Parameters of the floating_body node for the elastic barge (issue 6): the committed database of
# config/elastic_barge.yaml, six rigid and five beam modes, sectional loads at -25, 0 and 25 m.
#   ros2 run floating_body_node floating_body_node --ros-args --params-file config/elastic_params.yaml
# Everything not set here takes its default (the table in the README, section "The node").
floating_body:
  ros__parameters:
    database: elastic_barge.npz     # a bare name is looked up in the package's config/ (share) directory
    heading_deg: 150.0              # oblique seas: vertical and horizontal bending, torsion
    # sections: [0.0]               # not set: the database's sections between the ends (-25, 0, 25 m)
    # extra_damping: one value per mode, 11 here (surge ... torsion_1); not set: none
    horizon: 20.0
    prediction_rate: 2.0
    prediction_stride: 4
    record: true
    record_prediction_period: 10.0
