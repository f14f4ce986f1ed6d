//! The one contract every sampled law of the core implements.
//!
//! A law is built once from a validated configuration (which owns the sample period `dt`,
//! given by whoever runs the loop) and then stepped once per sample with O(1) work, no
//! allocation and no panic. The simulator, the daemon and the Python bindings drive laws only
//! through this trait (or through an enum that implements it, such as
//! [`PatientStabiliser`](crate::passivity::PatientStabiliser)): a new law is one `impl Law`
//! here and one enum arm per front, never a new dispatch layer.
//!
//! Non-finite or absurd input is a defined case: `step` returns the law's safe output (zero
//! force unless the law defines a damped fallback) and [`Law::fault`] says why.

use crate::Fault;

/// A sampled law: one input sample in, one output sample out.
pub trait Law {
    /// One input sample (e.g. [`PortInput`](crate::passivity::PortInput): hand velocity in
    /// m/s and received force in N).
    type Input: Copy;
    /// One output sample (e.g. the force to command, N).
    type Output: Copy;
    /// What the law exposes each sample for logging; `Copy`, no heap. One shape per family,
    /// documented with units.
    type Telemetry: Copy;

    /// Advances the law by one sample. O(1), never allocates, never panics.
    fn step(&mut self, input: &Self::Input) -> Self::Output;

    /// Telemetry of the last step.
    fn telemetry(&self) -> Self::Telemetry;

    /// Fault flags of the last step ([`Fault::NONE`] when the input was used as given).
    /// Saturation of the output is reported here too ([`Fault::SATURATED`]).
    fn fault(&self) -> Fault;

    /// Back to the state right after construction (the configuration is kept).
    fn reset(&mut self);

    /// Steps through a block of samples: `outputs[k] = step(&inputs[k])` for every `k` below
    /// the shorter of the two lengths, which is returned. State carries over between calls.
    fn run(&mut self, inputs: &[Self::Input], outputs: &mut [Self::Output]) -> usize {
        let n = inputs.len().min(outputs.len());
        for (input, output) in inputs.iter().zip(outputs.iter_mut()) {
            *output = self.step(input);
        }
        n
    }
}
