use lightwave::gpu::{Gpu, GpuOptions};
use lightwave::lightwave::renderer::Renderer;
use lightwave::lightwave::settings::{Mode, RenderSettings};
#[test]
fn probe() {
    let gpu = Gpu::new(&GpuOptions::default()).unwrap();
    let s = RenderSettings { mode: Mode::Accurate, ..Default::default() };
    let r = Renderer::new(&gpu, lightwave::scene::builtin("cornell").unwrap(), s).unwrap();
    let l = gpu.ledger();
    for a in &l.allocations {
        println!("A {} | {} | {} {} {} {}", a.name, a.detail, a.bytes, a.alignment, a.memory_type, a.heap);
    }
    for s in &l.sub_allocations {
        println!("S {} {} {} {}", s.name, s.offset, s.bytes, s.block_id);
    }
    println!("total {}", l.total_bytes);
    drop(r);
}
