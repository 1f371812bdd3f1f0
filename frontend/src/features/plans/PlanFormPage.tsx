export function PlanFormPage() { return <p>Coming.</p>; }
