# The llvm-mca model's f32 multiply-add peak: 24 independent fmla.4s accumulators
# (more than latency x pipes on every model used), operands from 4 registers.
# work: 96 MAC f32 (24 fmla.4s)
# LLVM-MCA-BEGIN fmla_peak
	fmla	v8.4s, v0.4s, v4.4s
	fmla	v9.4s, v1.4s, v5.4s
	fmla	v10.4s, v2.4s, v6.4s
	fmla	v11.4s, v3.4s, v7.4s
	fmla	v12.4s, v0.4s, v4.4s
	fmla	v13.4s, v1.4s, v5.4s
	fmla	v14.4s, v2.4s, v6.4s
	fmla	v15.4s, v3.4s, v7.4s
	fmla	v16.4s, v0.4s, v4.4s
	fmla	v17.4s, v1.4s, v5.4s
	fmla	v18.4s, v2.4s, v6.4s
	fmla	v19.4s, v3.4s, v7.4s
	fmla	v20.4s, v0.4s, v4.4s
	fmla	v21.4s, v1.4s, v5.4s
	fmla	v22.4s, v2.4s, v6.4s
	fmla	v23.4s, v3.4s, v7.4s
	fmla	v24.4s, v0.4s, v4.4s
	fmla	v25.4s, v1.4s, v5.4s
	fmla	v26.4s, v2.4s, v6.4s
	fmla	v27.4s, v3.4s, v7.4s
	fmla	v28.4s, v0.4s, v4.4s
	fmla	v29.4s, v1.4s, v5.4s
	fmla	v30.4s, v2.4s, v6.4s
	fmla	v31.4s, v3.4s, v7.4s
# LLVM-MCA-END
