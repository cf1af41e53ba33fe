# liftfeat::native::conv3x3::aarch64::conv_neon: the tap loop (for_each_tap
# inlined), one input channel's three taps of a kernel row per iteration;
# each tap multiply-adds 2 rows x 8 columns x 6 output channels (24 fmla.4s).
# Extracted from the counted binary:
#   aarch64-linux-gnu-objdump -d target-arm/aarch64-unknown-linux-gnu/release/liftfeat > d.txt
#   python3 -m tools.bench.arm_estimate --extract d.txt conv3x3::aarch64::conv_neon     # loop 1
# work: 288 MAC f32 (72 fmla.4s by element; 3 taps x 6 channels x 2 rows x 8 columns)
# LLVM-MCA-BEGIN conv3x3_neon
.Lloop:
	ldp	s13, s14, [x7, #-44]
	mov	x22, x7
	ldur	q11, [x19, #-24]
	ldur	q10, [x19, #-8]
	subs	x27, x27, #0x1
	ldur	q12, [x2, #-24]
	ldur	q9, [x2, #-8]
	fmla	v8.4s, v11.4s, v13.s[0]
	fmla	v31.4s, v10.4s, v13.s[0]
	fmla	v30.4s, v12.4s, v13.s[0]
	fmla	v29.4s, v9.4s, v13.s[0]
	fmla	v28.4s, v11.4s, v14.s[0]
	fmla	v27.4s, v10.4s, v14.s[0]
	fmla	v26.4s, v12.4s, v14.s[0]
	fmla	v25.4s, v9.4s, v14.s[0]
	ldp	s13, s14, [x7, #-36]
	fmla	v24.4s, v11.4s, v13.s[0]
	fmla	v23.4s, v10.4s, v13.s[0]
	fmla	v22.4s, v12.4s, v13.s[0]
	fmla	v21.4s, v9.4s, v13.s[0]
	fmla	v20.4s, v11.4s, v14.s[0]
	fmla	v19.4s, v10.4s, v14.s[0]
	fmla	v18.4s, v12.4s, v14.s[0]
	fmla	v17.4s, v9.4s, v14.s[0]
	ldp	s13, s14, [x7, #-28]
	fmla	v16.4s, v11.4s, v13.s[0]
	fmla	v7.4s, v10.4s, v13.s[0]
	fmla	v6.4s, v12.4s, v13.s[0]
	fmla	v5.4s, v9.4s, v13.s[0]
	fmla	v4.4s, v11.4s, v14.s[0]
	fmla	v3.4s, v10.4s, v14.s[0]
	ldur	q10, [x19, #-20]
	fmla	v2.4s, v12.4s, v14.s[0]
	fmla	v1.4s, v9.4s, v14.s[0]
	ldur	q12, [x19, #-4]
	ldp	s13, s14, [x7, #-12]
	ldur	q11, [x2, #-20]
	ldur	q9, [x2, #-4]
	fmla	v8.4s, v10.4s, v13.s[0]
	fmla	v31.4s, v12.4s, v13.s[0]
	fmla	v30.4s, v11.4s, v13.s[0]
	fmla	v29.4s, v9.4s, v13.s[0]
	ldur	s13, [x7, #-4]
	ld1r	{v15.4s}, [x22], #4
	fmla	v28.4s, v10.4s, v14.s[0]
	fmla	v27.4s, v12.4s, v14.s[0]
	fmla	v26.4s, v11.4s, v14.s[0]
	fmla	v25.4s, v9.4s, v14.s[0]
	fmla	v24.4s, v10.4s, v13.s[0]
	ldr	s14, [x7, #8]
	fmla	v23.4s, v12.4s, v13.s[0]
	fmla	v22.4s, v11.4s, v13.s[0]
	fmla	v21.4s, v9.4s, v13.s[0]
	ldr	s13, [x22]
	fmla	v20.4s, v15.4s, v10.4s
	fmla	v19.4s, v15.4s, v12.4s
	fmla	v18.4s, v15.4s, v11.4s
	fmla	v17.4s, v15.4s, v9.4s
	fmla	v16.4s, v10.4s, v13.s[0]
	fmla	v7.4s, v12.4s, v13.s[0]
	fmla	v6.4s, v11.4s, v13.s[0]
	fmla	v5.4s, v9.4s, v13.s[0]
	fmla	v4.4s, v10.4s, v14.s[0]
	fmla	v3.4s, v12.4s, v14.s[0]
	fmla	v2.4s, v11.4s, v14.s[0]
	ldp	q11, q10, [x19, #-16]
	fmla	v1.4s, v9.4s, v14.s[0]
	ldp	q12, q9, [x2, #-16]
	add	x2, x2, x14
	ldp	s13, s14, [x7, #20]
	add	x19, x19, x14
	fmla	v8.4s, v11.4s, v13.s[0]
	fmla	v31.4s, v10.4s, v13.s[0]
	fmla	v30.4s, v12.4s, v13.s[0]
	fmla	v29.4s, v9.4s, v13.s[0]
	fmla	v28.4s, v11.4s, v14.s[0]
	fmla	v27.4s, v10.4s, v14.s[0]
	fmla	v26.4s, v12.4s, v14.s[0]
	fmla	v25.4s, v9.4s, v14.s[0]
	ldp	s13, s14, [x7, #28]
	fmla	v24.4s, v11.4s, v13.s[0]
	fmla	v23.4s, v10.4s, v13.s[0]
	fmla	v22.4s, v12.4s, v13.s[0]
	fmla	v21.4s, v9.4s, v13.s[0]
	fmla	v20.4s, v11.4s, v14.s[0]
	fmla	v19.4s, v10.4s, v14.s[0]
	fmla	v18.4s, v12.4s, v14.s[0]
	fmla	v17.4s, v9.4s, v14.s[0]
	ldp	s13, s14, [x7, #36]
	add	x7, x7, #0x60
	fmla	v16.4s, v11.4s, v13.s[0]
	fmla	v7.4s, v10.4s, v13.s[0]
	fmla	v6.4s, v12.4s, v13.s[0]
	fmla	v5.4s, v9.4s, v13.s[0]
	fmla	v4.4s, v11.4s, v14.s[0]
	fmla	v3.4s, v10.4s, v14.s[0]
	fmla	v2.4s, v12.4s, v14.s[0]
	fmla	v1.4s, v9.4s, v14.s[0]
	b.ne	.Lloop
# LLVM-MCA-END
.Lout:

