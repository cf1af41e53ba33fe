"""Python side of liftfeat: PyTorch reference, export, data, synthetic pairs, evaluation, training, benchmarks."""
