# tract-linalg 0.23.10 arm64simd_mmm_f32_8x8_gen: the packed x packed loop,
# unrolled over 4 k steps (an 8 x 8 f32 tile in 16 accumulators).
# Extracted from the aarch64 build's object (tract-linalg's build script output):
#   aarch64-linux-gnu-objdump -d target-arm/aarch64-unknown-linux-gnu/release/build/tract-linalg-*/out/*-arm64simd_mmm_f32_8x8_gen.o > d.txt
#   python3 -m tools.bench.arm_estimate --extract d.txt arm64simd_mmm_f32_8x8     # loop 1
# work: 256 MAC f32 (64 fmla.4s; 8 x 8 tile x 4 k steps)
# LLVM-MCA-BEGIN tract_mmm_f32_8x8
.Lloop:
	fmla	v16.4s, v0.4s, v4.s[0]
	fmla	v17.4s, v1.4s, v4.s[0]
	fmla	v18.4s, v0.4s, v4.s[1]
	fmla	v19.4s, v1.4s, v4.s[1]
	fmla	v20.4s, v0.4s, v4.s[2]
	fmla	v21.4s, v1.4s, v4.s[2]
	fmla	v22.4s, v0.4s, v4.s[3]
	fmla	v23.4s, v1.4s, v4.s[3]
	fmla	v24.4s, v0.4s, v5.s[0]
	fmla	v25.4s, v1.4s, v5.s[0]
	fmla	v26.4s, v0.4s, v5.s[1]
	fmla	v27.4s, v1.4s, v5.s[1]
	fmla	v28.4s, v0.4s, v5.s[2]
	fmla	v29.4s, v1.4s, v5.s[2]
	fmla	v30.4s, v0.4s, v5.s[3]
	fmla	v31.4s, v1.4s, v5.s[3]
	ld1	{v0.4s, v1.4s}, [x1], #32
	ld1	{v4.4s, v5.4s}, [x2], #32
	fmla	v16.4s, v0.4s, v4.s[0]
	fmla	v17.4s, v1.4s, v4.s[0]
	fmla	v18.4s, v0.4s, v4.s[1]
	fmla	v19.4s, v1.4s, v4.s[1]
	fmla	v20.4s, v0.4s, v4.s[2]
	fmla	v21.4s, v1.4s, v4.s[2]
	fmla	v22.4s, v0.4s, v4.s[3]
	fmla	v23.4s, v1.4s, v4.s[3]
	fmla	v24.4s, v0.4s, v5.s[0]
	fmla	v25.4s, v1.4s, v5.s[0]
	fmla	v26.4s, v0.4s, v5.s[1]
	fmla	v27.4s, v1.4s, v5.s[1]
	fmla	v28.4s, v0.4s, v5.s[2]
	fmla	v29.4s, v1.4s, v5.s[2]
	fmla	v30.4s, v0.4s, v5.s[3]
	fmla	v31.4s, v1.4s, v5.s[3]
	ld1	{v0.4s, v1.4s}, [x1], #32
	ld1	{v4.4s, v5.4s}, [x2], #32
	fmla	v16.4s, v0.4s, v4.s[0]
	fmla	v17.4s, v1.4s, v4.s[0]
	fmla	v18.4s, v0.4s, v4.s[1]
	fmla	v19.4s, v1.4s, v4.s[1]
	fmla	v20.4s, v0.4s, v4.s[2]
	fmla	v21.4s, v1.4s, v4.s[2]
	fmla	v22.4s, v0.4s, v4.s[3]
	fmla	v23.4s, v1.4s, v4.s[3]
	fmla	v24.4s, v0.4s, v5.s[0]
	fmla	v25.4s, v1.4s, v5.s[0]
	fmla	v26.4s, v0.4s, v5.s[1]
	fmla	v27.4s, v1.4s, v5.s[1]
	fmla	v28.4s, v0.4s, v5.s[2]
	fmla	v29.4s, v1.4s, v5.s[2]
	fmla	v30.4s, v0.4s, v5.s[3]
	fmla	v31.4s, v1.4s, v5.s[3]
	ld1	{v0.4s, v1.4s}, [x1], #32
	ld1	{v4.4s, v5.4s}, [x2], #32
	fmla	v16.4s, v0.4s, v4.s[0]
	fmla	v17.4s, v1.4s, v4.s[0]
	fmla	v18.4s, v0.4s, v4.s[1]
	fmla	v19.4s, v1.4s, v4.s[1]
	fmla	v20.4s, v0.4s, v4.s[2]
	fmla	v21.4s, v1.4s, v4.s[2]
	fmla	v22.4s, v0.4s, v4.s[3]
	fmla	v23.4s, v1.4s, v4.s[3]
	fmla	v24.4s, v0.4s, v5.s[0]
	fmla	v25.4s, v1.4s, v5.s[0]
	fmla	v26.4s, v0.4s, v5.s[1]
	fmla	v27.4s, v1.4s, v5.s[1]
	fmla	v28.4s, v0.4s, v5.s[2]
	fmla	v29.4s, v1.4s, v5.s[2]
	fmla	v30.4s, v0.4s, v5.s[3]
	fmla	v31.4s, v1.4s, v5.s[3]
	ld1	{v0.4s, v1.4s}, [x1], #32
	ld1	{v4.4s, v5.4s}, [x2], #32
	sub	x3, x3, #0x4
	cmp	x3, #0x4
	b.ge	.Lloop
# LLVM-MCA-END
.Lout:

