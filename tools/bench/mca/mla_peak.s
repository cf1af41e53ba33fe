# The llvm-mca model's int32 multiply-add peak: 24 independent mla.4s accumulators.
# work: 96 MAC i32 (24 mla.4s)
# LLVM-MCA-BEGIN mla_peak
	mla	v8.4s, v0.4s, v4.4s
	mla	v9.4s, v1.4s, v5.4s
	mla	v10.4s, v2.4s, v6.4s
	mla	v11.4s, v3.4s, v7.4s
	mla	v12.4s, v0.4s, v4.4s
	mla	v13.4s, v1.4s, v5.4s
	mla	v14.4s, v2.4s, v6.4s
	mla	v15.4s, v3.4s, v7.4s
	mla	v16.4s, v0.4s, v4.4s
	mla	v17.4s, v1.4s, v5.4s
	mla	v18.4s, v2.4s, v6.4s
	mla	v19.4s, v3.4s, v7.4s
	mla	v20.4s, v0.4s, v4.4s
	mla	v21.4s, v1.4s, v5.4s
	mla	v22.4s, v2.4s, v6.4s
	mla	v23.4s, v3.4s, v7.4s
	mla	v24.4s, v0.4s, v4.4s
	mla	v25.4s, v1.4s, v5.4s
	mla	v26.4s, v2.4s, v6.4s
	mla	v27.4s, v3.4s, v7.4s
	mla	v28.4s, v0.4s, v4.4s
	mla	v29.4s, v1.4s, v5.4s
	mla	v30.4s, v2.4s, v6.4s
	mla	v31.4s, v3.4s, v7.4s
# LLVM-MCA-END
