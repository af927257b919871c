// Placeholder translation unit so the render library exists before the renderer lands.
namespace terracut::render_detail { int placeholder() { return 0; } }
