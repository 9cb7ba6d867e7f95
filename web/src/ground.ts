// What the 3D view (in its worker) and the page's top views both draw of a course's ground.

/** The corridor's two edges: the centre line (x, y) moved by ``halfWidth`` along its normal,
 * one side then the other (none for a half width of 0). */
export function corridorEdges(x: number[], y: number[], halfWidth: number): { x: number[]; y: number[] }[] {
  if (!(halfWidth > 0)) return [];
  return [1, -1].map((side) => {
    const ex: number[] = [], ey: number[] = [];
    for (let i = 0; i < x.length; i++) {
      const j = Math.min(i + 1, x.length - 1), k = Math.max(i - 1, 0);
      const dx = x[j] - x[k], dy = y[j] - y[k], n = Math.hypot(dx, dy) || 1;
      ex.push(x[i] - (side * halfWidth * dy) / n);
      ey.push(y[i] + (side * halfWidth * dx) / n);
    }
    return { x: ex, y: ey };
  });
}
