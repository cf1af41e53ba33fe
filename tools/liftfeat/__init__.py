"""LiftFeat network, reference pipeline, ONNX export, int8 quantisation and parity tools.

Modules:
    model          -- the network (state_dict compatible with the authors' checkpoints)
    layers         -- small conv building blocks
    heads          -- keypoint, descriptor and normal heads
    lifting        -- the 3D geometry-aware feature lifting (``feature_boost``)
    calibration    -- keypoint-softmax calibration folded into the keypoint head
    reference      -- the reference post-processing of MODEL.md section 5
    seeded         -- seeded random weights with a non-degenerate output
    export         -- ONNX export with an onnxruntime check
    export_direct  -- the normal head's last step written for tract's direct convolution
    quantize       -- static int8 QDQ quantisation
    photos         -- the photos that calibrate and measure int8
    drift          -- f32 vs int8 agreement report
    fixtures       -- parity fixtures for the Rust tests
    bench          -- CPU timings
"""
